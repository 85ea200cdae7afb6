"""Training runs of the registered algorithms: the run loop, demonstrations, atomic checkpoints, resume."""
