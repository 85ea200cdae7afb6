"""Scale-out: sweeps of algorithms x seeds x task variants x hyperparameters on Ray Tune
(:mod:`siege_mj.sweep.tune`), each trial a training run plus its evaluation
(:mod:`siege_mj.sweep.trial`), declared in a sweep file (:mod:`siege_mj.sweep.spec`)."""
