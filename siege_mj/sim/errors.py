"""The simulator's own errors, in a module without MuJoCo so the CLI can catch them cheaply."""

from __future__ import annotations


class PhysicsDivergenceError(RuntimeError):
    """MuJoCo raised a warning (bad qacc, NaN control, contact buffer full, ...) during a step."""


class MissingExtraError(ImportError):
    """A backend or feature needs an optional extra that is not installed (the message says which)."""
