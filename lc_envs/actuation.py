"""Actuation: the motor torques checked and clipped, and the delay after which the motors
apply the action received."""

from __future__ import annotations

import collections
import math
from collections.abc import Callable, Iterable

import numpy as np

__all__ = ["ActuationDelay", "checked_torques"]


def checked_torques(action, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """The action as float64 torques [N m] clipped to [low, high].

    Raises:
        ValueError: for anything but a finite array of one torque per motor.
    """
    try:
        u = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"action must be an array of {len(high)} motor torques [N m], got {action!r}") from None
    if u.shape != high.shape:
        raise ValueError(f"action must have shape ({len(high)},), got shape {u.shape}")
    # one dot product is finite for every finite action but the huge (> 1e154 N m) ones
    if not math.isfinite(u.dot(u)) and not np.isfinite(u).all():
        raise ValueError(f"action contains NaN or inf: {u.tolist()}")
    return u.clip(low, high)


class ActuationDelay:
    """A queue of the actions received but not yet applied (zero torque until the first arrives).

    Args:
        delay: control periods between receiving an action and applying it (>= 0).
        n_motors: the size of an action.
    """

    def __init__(self, delay: int, n_motors: int):
        self.delay = delay
        self._n = n_motors
        self._pending: collections.deque[np.ndarray] = collections.deque()

    def reset(self, pending: Iterable | None = None, check: Callable[[object], np.ndarray] | None = None) -> None:
        """Start an episode with ``delay`` zero actions pending, or with ``pending`` (oldest
        first, each passed through ``check``)."""
        if pending is None:
            self._pending = collections.deque(np.zeros(self._n) for _ in range(self.delay))
            return
        actions = [check(a) if check is not None else np.asarray(a, dtype=np.float64) for a in pending]
        if len(actions) != self.delay:
            raise ValueError(f"options['pending_actions'] must hold action_delay = {self.delay} actions, "
                             f"got {len(actions)}")
        self._pending = collections.deque(actions)

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """Receive ``u``; the action to apply now."""
        if not self._pending:
            return u
        self._pending.append(u)
        return self._pending.popleft()

    def pending(self) -> list[np.ndarray]:
        """Copies of the pending actions, oldest first."""
        return [a.copy() for a in self._pending]
