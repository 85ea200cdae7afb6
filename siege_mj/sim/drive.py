"""Differential-drive conversions: body (v, ω) <-> wheel angular speeds, and the command envelope."""

from __future__ import annotations

import functools

import numpy as np

from siege_mj.config import VehicleSpec

NOMINAL_VEHICLE = VehicleSpec()


def saturate(
    commands: np.ndarray, spec: VehicleSpec = NOMINAL_VEHICLE, out: np.ndarray | None = None
) -> np.ndarray:
    """Clip (..., 2) commands [v m/s, ω rad/s] to the envelope v ∈ [min, max], |ω| ≤ max yaw rate.

    The result goes to ``out`` (same shape) when given, else to a new array.
    """
    commands = np.asarray(commands, dtype=float)
    if out is None:
        out = np.empty_like(commands)
    np.clip(commands[..., 0], spec.min_speed_mps, spec.max_speed_mps, out=out[..., 0])
    np.clip(commands[..., 1], -spec.max_yaw_rate_radps, spec.max_yaw_rate_radps, out=out[..., 1])
    return out


def body_to_wheel_speeds(commands: np.ndarray, spec: VehicleSpec = NOMINAL_VEHICLE) -> np.ndarray:
    """(..., 2) [v, ω] -> (..., 2) [left, right] wheel angular speeds in rad/s: (v ∓ ω·b/2)/r."""
    commands = np.asarray(commands, dtype=float)
    half_track = 0.5 * spec.track_m
    left = (commands[..., 0] - commands[..., 1] * half_track) / spec.wheel_radius_m
    right = (commands[..., 0] + commands[..., 1] * half_track) / spec.wheel_radius_m
    return np.stack([left, right], axis=-1)


def wheel_to_body_speeds(
    wheel_speeds: np.ndarray, spec: VehicleSpec = NOMINAL_VEHICLE
) -> np.ndarray:
    """(..., 2) [left, right] wheel speeds in rad/s -> (..., 2) [v m/s, ω rad/s]; inverse of the above."""
    wheel_speeds = np.asarray(wheel_speeds, dtype=float)
    rim_left = wheel_speeds[..., 0] * spec.wheel_radius_m
    rim_right = wheel_speeds[..., 1] * spec.wheel_radius_m
    return np.stack([0.5 * (rim_left + rim_right), (rim_right - rim_left) / spec.track_m], axis=-1)


def action_to_commands(
    action: np.ndarray, spec: VehicleSpec = NOMINAL_VEHICLE, n_pursuers: int | None = None
) -> np.ndarray:
    """Map a flat action of 2n values in [-1, 1] to (n, 2) [v, ω] commands.

    v = (a_v + 1)/2 · v_max (so -1 is standstill), ω = a_ω · ω_max. Out-of-range values are clipped.
    The action must be numbers of exactly shape (2n,) (``n_pursuers`` when given, else any even
    length): nothing is broadcast or flattened, since a (2,) action meant for one pursuer, or a
    (n, 2) array, would otherwise drive the team without a word. NaN or inf raises ValueError naming
    the entry.
    """
    try:
        raw = np.asarray(action)
    except (ValueError, TypeError) as err:  # a ragged list: numpy's message names no action
        raise ValueError(
            f"action must be a flat array of numbers, got {action!r:.60} ({err})"
        ) from None
    if raw.dtype.kind not in "biuf":
        raise ValueError(f"action must be numbers, got an array of {raw.dtype}")
    expected = None if n_pursuers is None else (2 * n_pursuers,)
    if raw.ndim != 1 or raw.size % 2 or (expected is not None and raw.shape != expected):
        wanted = f"shape {expected}" if expected else "a flat, even number of values"
        raise ValueError(
            f"action must have {wanted} (v, ω per pursuer, pursuer by pursuer), got shape {raw.shape}"
        )
    action = raw.astype(float, copy=False)
    if not np.isfinite(action).all():
        i = int(np.flatnonzero(~np.isfinite(action))[0])
        raise ValueError(
            f"action[{i}] (pursuer {i // 2} {'v' if i % 2 == 0 else 'ω'}) is {action[i]}: actions must be finite"
        )
    scale, offset = _action_map(spec)
    # np.minimum/np.maximum: np.clip's Python wrapper costs more than the work on a few values.
    return np.minimum(np.maximum(action, -1.0), 1.0).reshape(-1, 2) * scale + offset


@functools.cache
def _action_map(spec: VehicleSpec) -> tuple[np.ndarray, np.ndarray]:
    """(scale, offset) with commands = clip(action) * scale + offset."""
    half_range = 0.5 * (spec.max_speed_mps - spec.min_speed_mps)
    scale = np.array([half_range, spec.max_yaw_rate_radps])
    offset = np.array([spec.min_speed_mps + half_range, 0.0])
    return scale, offset


def commands_to_action(commands: np.ndarray, spec: VehicleSpec = NOMINAL_VEHICLE) -> np.ndarray:
    """Inverse of :func:`action_to_commands` (commands are saturated first)."""
    cmd = saturate(commands, spec)
    a_v = 2.0 * (cmd[:, 0] - spec.min_speed_mps) / (spec.max_speed_mps - spec.min_speed_mps) - 1.0
    return (
        np.stack([a_v, cmd[:, 1] / spec.max_yaw_rate_radps], axis=1).reshape(-1).astype(np.float32)
    )
