"""siege-mj: a MuJoCo benchmark for cooperative capture of an evading two-wheel UGV."""

from __future__ import annotations

from gymnasium.envs.registration import register

__version__ = "0.1.0"

# Registered ids never change behaviour; a changed default gets a new id (-v1).
register(id="siege_mj/Siege-v0", entry_point="siege_mj.env:SiegeEnv", kwargs={"backend": "mujoco"})
register(id="siege_mj/SiegeKinematic-v0", entry_point="siege_mj.env:SiegeEnv", kwargs={"backend": "kinematic"})
