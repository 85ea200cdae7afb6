"""Adapters of the task to the ecosystem's APIs: Gymnasium, PettingZoo (parallel) and dm_env."""
