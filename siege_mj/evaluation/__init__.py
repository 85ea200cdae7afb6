"""Evaluation: policy resolution, the seeded episode runner, metrics and their statistics."""
