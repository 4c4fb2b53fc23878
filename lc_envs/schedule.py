"""Desired energy H_d as a constant or a piecewise-constant schedule of (time, H_d) steps."""

from __future__ import annotations

import bisect
from collections.abc import Sequence

import numpy as np

from lc_envs.validation import numeric_array

__all__ = ["EnergySchedule"]


class EnergySchedule:
    """Piecewise-constant H_d(t) [J].

    Args:
        spec: a number (constant H_d) or a sequence of ``(time, H_d)`` pairs with strictly
            increasing times, the first at 0 s; H_d ≥ 0 everywhere. ``[(0, 1.0), (20, 0.0)]``
            is Paper E's switch from 1 J to 0 at 20 s.
    """

    def __init__(self, spec: float | Sequence[Sequence[float]]):
        what = "a number or a list of (time, H_d) pairs"
        try:
            arr = numeric_array(spec, "H_d", what)
        except ValueError:
            raise ValueError(f"H_d must be {what}, got {spec!r}") from None
        if arr.ndim == 0:
            steps = [(0.0, float(arr))]
        elif arr.ndim == 2 and arr.shape[1] == 2:
            steps = [(float(t), float(h)) for t, h in arr]
        elif arr.size == 0:
            steps = []
        else:
            raise ValueError(f"H_d must be {what}, got {spec!r}")
        if not steps:
            raise ValueError("H_d schedule must have at least one (time, H_d) step")
        times = [t for t, _ in steps]
        values = [h for _, h in steps]
        if times[0] != 0.0:
            raise ValueError(f"H_d schedule must start at time 0, got {times[0]}")
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ValueError(f"H_d schedule times must be strictly increasing, got {times}")
        if not all(np.isfinite(values)) or min(values) < 0.0 or not all(np.isfinite(times)):
            raise ValueError(f"H_d values must be finite and >= 0 J, got {values}")
        self.times = times
        self.values = values

    def __call__(self, t: float) -> float:
        """H_d at time t [s]."""
        return self.values[bisect.bisect_right(self.times, t) - 1]

    def segments(self, end: float) -> list[tuple[float, float, float]]:
        """(start, stop, H_d) of each constant segment that begins before ``end`` [s]."""
        bounds = [t for t in self.times if t < end] + [end]
        return [(bounds[i], bounds[i + 1], self.values[i]) for i in range(len(bounds) - 1)]

    def as_list(self) -> list[list[float]]:
        """JSON-friendly ``[[time, H_d], ...]``."""
        return [[t, h] for t, h in zip(self.times, self.values, strict=True)]
