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
    # np.clip's value, min(max(x, low), high), without its Python wrapper's cost.
    np.maximum(commands[..., 0], spec.min_speed_mps, out=out[..., 0])
    np.minimum(out[..., 0], spec.max_speed_mps, out=out[..., 0])
    np.maximum(commands[..., 1], -spec.max_yaw_rate_radps, out=out[..., 1])
    np.minimum(out[..., 1], spec.max_yaw_rate_radps, out=out[..., 1])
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
    the entry; so do booleans (True is not a speed).
    """
    return _map_actions(action, spec, n_pursuers, worlds=False)


def actions_to_commands(
    actions: np.ndarray, spec: VehicleSpec = NOMINAL_VEHICLE, n_pursuers: int | None = None
) -> np.ndarray:
    """:func:`action_to_commands` of every row of (W, 2n) ``actions``: (W, n, 2) commands.

    Row w's commands are bit for bit ``action_to_commands(actions[w])`` (the same elementwise
    operations); a bad entry raises ValueError naming its world.
    """
    return _map_actions(actions, spec, n_pursuers, worlds=True)


def _map_actions(
    action: np.ndarray, spec: VehicleSpec, n_pursuers: int | None, worlds: bool
) -> np.ndarray:
    name = "actions" if worlds else "action"
    try:
        raw = np.asarray(action)
    except (ValueError, TypeError) as err:  # a ragged list: numpy's message names no action
        raise ValueError(
            f"{name} must be an array of numbers, got {action!r:.60} ({err})"
        ) from None
    if raw.dtype.kind not in "iuf":  # a bool array would drive at True = 1, False = 0
        raise ValueError(f"{name} must be numbers, got an array of {raw.dtype}")
    length = raw.shape[-1] if raw.ndim else 0
    bad_length = length % 2 or (n_pursuers is not None and length != 2 * n_pursuers)
    if raw.ndim != (2 if worlds else 1) or bad_length:
        expected = "(W, 2n)" if worlds else "(2n,)"
        if n_pursuers is not None:
            expected = f"({'W, ' if worlds else ''}{2 * n_pursuers}{'' if worlds else ','})"
        raise ValueError(
            f"{name} must have shape {expected} (v, ω per pursuer, pursuer by pursuer), "
            f"got shape {raw.shape}"
        )
    action = raw.astype(float, copy=False)
    if not np.isfinite(action).all():
        index = np.argwhere(~np.isfinite(action))[0]
        i = int(index[-1])
        where = f"world {int(index[0])}, " if worlds else ""
        raise ValueError(
            f"{name}{list(index.tolist())} ({where}pursuer {i // 2} {'v' if i % 2 == 0 else 'ω'}) "
            f"is {action[tuple(index)]}: actions must be finite"
        )
    scale, offset = _action_map(spec)
    # np.minimum/np.maximum: np.clip's Python wrapper costs more than the work on a few values.
    clipped = np.minimum(np.maximum(action, -1.0), 1.0)
    return clipped.reshape(*clipped.shape[:-1], -1, 2) * scale + offset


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
