"""Flat infos (the ``-v1`` envs): the same keys at reset and at every step, each value a number, a
bool or a fixed-shape float array, so TorchRL, SuperSuit and Gymnasium's wrappers can stack them.

The ``-v0`` envs' infos are richer (nested dicts, the scenario, a string outcome) and put the
episode metrics under ``episode``, the key SB3's Monitor and Gymnasium's RecordEpisodeStatistics
reserve for their own ``{r, l, t}``. Here the metrics are ``siege_*`` keys, valid on the step
that ends the episode. A time that has not occurred is -1, not NaN: NaN never equals itself, so
PettingZoo's seed test and any equality check of two infos would fail on it.

=========================== ============= ====================================================
key                         value         meaning
=========================== ============= ====================================================
``time_s``                  float         simulated time
``episode_seed``            int           the scenario seed of this episode
``individual_rewards``      float[n]      each pursuer's dense term (0 at reset)
``cooperative_reward``      float         the shared term (0 at reset)
``reward_terms``            float[k]      the reward's terms, named by ``env.reward_term_names``
``target_evading``          bool          the evader is in its evading mode
``distances_m``             float[n]      pursuer–target distances
``neighbour_angles_deg``    float[n]      angles at the target between angular neighbours
``target_inside_polygon``   bool          the target lies inside the pursuers' polygon
``encircled``               bool          the encirclement holds now
``captured_now``            bool          the capture condition holds now
``outcome``                 int           index into ``OUTCOMES`` once ended, -1 before
``is_success``              bool          ended in a capture (SB3's success-rate key)
``TimeLimit.truncated``     bool          ended by the time limit (SB3's bootstrap marker)
``siege_steps``             int           control steps so far
``siege_capture_time_s``    float         time of capture, -1 unless captured
``siege_formation_time_s``  float         first time the encirclement held, -1 if never
``siege_path_length_m``     float[n]      path driven by each pursuer so far
=========================== ============= ====================================================
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from siege_mj.task import rules
from siege_mj.task.worlds import OUTCOMES, SiegeWorlds

INFO_FORMATS = ("rich", "flat")
NOT_YET = -1.0  # a time that has not occurred


def flat_info(worlds: SiegeWorlds, world: int, at_reset: bool) -> dict[str, Any]:
    """World ``world``'s flat info after a reset (``at_reset``) or a step."""
    j = worlds.judgement
    n = worlds.n
    outcome = None if at_reset else worlds.outcome(world)
    n_terms = len(worlds.reward.term_names)
    capture, formation = worlds.capture_time_s[world], worlds.formation_time_s[world]
    return {
        "time_s": float(worlds.time_s[world]),
        "episode_seed": int(worlds.seeds[world]),
        "individual_rewards": np.zeros(n) if at_reset else j.individual[world].astype(float),
        "cooperative_reward": 0.0 if at_reset else float(j.cooperative[world]),
        "reward_terms": np.zeros(n_terms) if at_reset else j.terms[world].astype(float),
        "target_evading": bool(worlds.target_evading[world]),
        "distances_m": j.distances[world].astype(float),
        "neighbour_angles_deg": np.degrees(j.neighbour_angles[world]),
        "target_inside_polygon": bool(j.inside[world]),
        "encircled": bool(j.encircled[world]),
        "captured_now": bool(j.captured_now[world]),
        "outcome": -1 if outcome is None else OUTCOMES.index(outcome),
        "is_success": outcome == "captured",
        "TimeLimit.truncated": outcome in ("timeout", "diverged"),
        "siege_steps": int(worlds.steps[world]),
        "siege_capture_time_s": NOT_YET if np.isnan(capture) else float(capture),
        "siege_formation_time_s": NOT_YET if np.isnan(formation) else float(formation),
        "siege_path_length_m": worlds.path_length_m[world].astype(float),
    }


_FLAT_CODE = np.array(
    [-1] + [OUTCOMES.index(name) for name in rules.OUTCOME_CODES[1:]], dtype=np.int64
)  # rules' outcome code -> index into OUTCOMES (-1: running)


def flat_infos(worlds: SiegeWorlds, at_reset: np.ndarray) -> dict[str, Any]:
    """:func:`flat_info` of every world as Gymnasium's vector envs stack single-env infos: one
    (W, ...) array per key, of the key's type, beside its ``_key`` mask (every world). Rows where
    ``at_reset`` hold the info of a reset, the others that of the step just taken."""
    j = worlds.judgement
    stepped = ~np.asarray(at_reset, dtype=bool)
    codes = np.where(stepped, _FLAT_CODE[worlds.outcome_codes], -1)
    try:
        seeds = worlds.seeds.astype(np.int64)
    except OverflowError:  # seeds beyond 64 bits stay Python ints
        seeds = worlds.seeds.copy()
    column = stepped[:, None]
    values = {
        "time_s": worlds.time_s.astype(float),
        "episode_seed": seeds,
        "individual_rewards": np.where(column, j.individual, 0.0).astype(float),
        "cooperative_reward": np.where(stepped, j.cooperative, 0.0).astype(float),
        "reward_terms": np.where(column, j.terms, 0.0).astype(float),
        "target_evading": worlds.target_evading.astype(bool),
        "distances_m": j.distances.astype(float),
        "neighbour_angles_deg": np.degrees(j.neighbour_angles),
        "target_inside_polygon": j.inside.astype(bool),
        "encircled": j.encircled.astype(bool),
        "captured_now": j.captured_now.astype(bool),
        "outcome": codes,
        "is_success": codes == OUTCOMES.index("captured"),
        "TimeLimit.truncated": np.isin(
            codes, [OUTCOMES.index("timeout"), OUTCOMES.index("diverged")]
        ),
        "siege_steps": worlds.steps.astype(np.int64),
        "siege_capture_time_s": np.nan_to_num(worlds.capture_time_s, nan=NOT_YET),
        "siege_formation_time_s": np.nan_to_num(worlds.formation_time_s, nan=NOT_YET),
        "siege_path_length_m": worlds.path_length_m.astype(float),
    }
    every = np.ones(worlds.n_worlds, dtype=bool)
    out: dict[str, Any] = {}
    for key, value in values.items():
        out[key], out[f"_{key}"] = value, every
    return out


def numpy_info(info: dict[str, Any]) -> dict[str, Any]:
    """``info`` with every number a 0-d numpy array of its type (arrays stay as they are)."""
    return {key: np.asarray(value) for key, value in info.items()}


class NumpyInfos(gym.Wrapper):
    """The flat infos with numpy values (0-d arrays for numbers), for readers that ask every value
    for its ``dtype``: TorchRL's ``auto_register_info_dict()``. The plain ``-v1`` infos keep
    Python numbers, which Gymnasium's vector envs stack into typed arrays and JSON can write."""

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        observation, info = self.env.reset(**kwargs)
        return observation, numpy_info(info)

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        observation, reward, terminated, truncated, info = self.env.step(action)
        return observation, reward, terminated, truncated, numpy_info(info)
