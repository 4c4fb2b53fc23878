"""The desired orbit L_d of a task and the phase-free distance of a state to it.

Reference orbit. On L_d the arm is on the submanifold (x = ẋ = 0) with H = H_d, and both
papers' closed loops reduce there to the conservative 1-DoF motion (Paper F (22b) with
H̃ = 0 and exact friction compensation; Paper E (17b) with η = η_d):

    q̇ = Zᵀ(q) v,      Λn(q) v̇ = −Γn(q, q̇) v − Z(q) ∇U(q).

The reference is that motion, integrated with the task's model (no friction, no
controller) from the potential's constrained minimum q̄ with ½ Λn v² = H_d, for one period
T (the first upward return to the section s = Z(q̄)·(q − q̄) = 0), and sampled densely.
:meth:`lc_envs.tasks.LimitCycleTask.reference_orbit` computes it once per task content and
H_d in a process (:func:`shared_orbit`): environments that differ in what the orbit does not
depend on (friction, say, across an envelope map) share it.

Distance. States are compared in link coordinates (q, q̇) with the weighted metric

    d² = ‖q − q_o‖² + ‖q̇ − q̇_o‖² / ω²,      ω = 2π / T   [rad],

which makes a velocity error count like the position error of the same phase in a harmonic
motion of the orbit's frequency. The distance to the orbit is the minimum over the closed
curve (nearest sample, refined on the two adjacent chords): zero on L_d whatever the phase.
For H_d = 0 the orbit is the point (q̄, 0) and ω is the small-oscillation frequency along
the submanifold at q̄.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.integrate
from scipy.spatial import cKDTree

__all__ = ["SAMPLES", "ReferenceOrbit", "integrate_reference_orbit", "shared_orbit"]

#: samples of one period of the reference orbit
SAMPLES = 2000
_RTOL, _ATOL = 1e-11, 1e-12


@dataclass(frozen=True)
class ReferenceOrbit:
    """One period of the desired orbit in link coordinates, densely sampled."""

    q: np.ndarray  # (N, n) [rad]
    qdot: np.ndarray  # (N, n) [rad/s]
    period: float | None  # [s]; None for the equilibrium (H_d = 0)
    omega: float  # velocity weight [rad/s]
    q_bar: np.ndarray  # the potential's constrained minimum [rad]
    direction: np.ndarray  # Z(q̄): the oscillating coordinate s = direction·(q − q̄)
    H_d: float
    _tree: cKDTree | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        if self.period is not None:
            object.__setattr__(self, "_tree", cKDTree(self._points(self.q[:-1], self.qdot[:-1])))

    def _points(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        return np.hstack([q, qdot / self.omega])

    def section(self, q: np.ndarray) -> np.ndarray | float:
        """The oscillating coordinate s = Z(q̄)·(q − q̄) [rad] (rows of q, or one q)."""
        return (q - self.q_bar) @ self.direction

    def distance(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Phase-free weighted distance [rad] of each state (rows of q, q̇) to the orbit."""
        curve = self._points(self.q, self.qdot)
        pts = self._points(np.atleast_2d(q), np.atleast_2d(qdot))
        if self.period is None:
            return np.linalg.norm(pts - curve[0], axis=1)
        _, nearest = self._tree.query(pts)
        n = len(curve) - 1  # the last sample closes the curve (equals the first)
        best = np.full(len(pts), np.inf)
        for shift in (-1, 0):  # chords (i-1, i) and (i, i+1)
            a = curve[(nearest + shift) % n]
            b = curve[(nearest + shift + 1) % n]
            ab = b - a
            t = np.clip(np.einsum("ij,ij->i", pts - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
            best = np.minimum(best, np.linalg.norm(pts - (a + t[:, None] * ab), axis=1))
        return best


_SHARED: OrderedDict[tuple[str, float], ReferenceOrbit] = OrderedDict()
_SHARED_SIZE = 64


def shared_orbit(fingerprint: str, H_d: float, integrate: Callable[[], ReferenceOrbit]) -> ReferenceOrbit:
    """The orbit of a task with this fingerprint at H_d, integrated the first time it is asked for."""
    key = (fingerprint, H_d)
    if key in _SHARED:
        _SHARED.move_to_end(key)
    else:
        _SHARED[key] = integrate()
        while len(_SHARED) > _SHARED_SIZE:
            _SHARED.popitem(last=False)
    return _SHARED[key]


def integrate_reference_orbit(task, H_d: float) -> ReferenceOrbit:
    """Integrate the reference orbit of a :class:`~lc_envs.tasks.LimitCycleTask` at H_d [J].

    Raises:
        RuntimeError: if the motion does not return to its section within 20 linear periods.
    """
    ns = task.nullspace
    q_bar = task.q_bar
    n = len(q_bar)
    dec0 = ns.evaluate(q_bar, np.zeros(n))
    z0 = dec0.Z
    # small-oscillation frequency along the submanifold at q̄: d²U/ds² / Λn
    curvature = float(z0 @ task.potential.hessian(q_bar) @ z0)
    omega0 = np.sqrt(max(curvature, 1e-12) / dec0.Lambda_n)
    if H_d <= 0.0:
        return ReferenceOrbit(q_bar[None], np.zeros((1, n)), None, omega0, q_bar, z0, H_d)

    def rhs(_t, y):
        q, v = y[:n], y[n]
        z = ns.evaluate(q, np.zeros(n), gamma=False).Z
        dec = ns.evaluate(q, z * v)
        vdot = -(dec.Gamma_n * v + float(dec.Z @ task.potential.gradient(q))) / dec.Lambda_n
        return np.append(dec.Z * v, vdot)

    def section(_t, y):
        return float(z0 @ (y[:n] - q_bar))

    section.direction = 1.0
    y0 = np.append(q_bar, np.sqrt(2.0 * H_d / dec0.Lambda_n))
    t_guess = 2.0 * np.pi / omega0
    # skip the start (on the section): look for the return after a quarter of the linear period
    first = scipy.integrate.solve_ivp(rhs, (0.0, 0.25 * t_guess), y0, method="DOP853", rtol=_RTOL, atol=_ATOL)
    rest = scipy.integrate.solve_ivp(rhs, (first.t[-1], 20.0 * t_guess), first.y[:, -1], method="DOP853",
                                     rtol=_RTOL, atol=_ATOL, events=section, dense_output=True)
    if not rest.t_events[0].size:
        raise RuntimeError(f"the reference orbit at H_d = {H_d} J did not return to its section")
    period = float(rest.t_events[0][0])
    times = np.linspace(0.0, period, SAMPLES + 1)
    early = times <= first.t[-1]
    ys = np.empty((len(times), n + 1))
    if early.any():
        ys[early] = scipy.integrate.solve_ivp(rhs, (0.0, first.t[-1]), y0, method="DOP853", rtol=_RTOL, atol=_ATOL,
                                              t_eval=times[early]).y.T
    ys[~early] = rest.sol(times[~early]).T
    ys[-1] = ys[0]  # close the curve exactly
    q = ys[:, :n]
    zs = np.array([ns.evaluate(qi, np.zeros(n), gamma=False).Z for qi in q])
    return ReferenceOrbit(q, zs * ys[:, n:], period, 2.0 * np.pi / period, q_bar, z0, H_d)
