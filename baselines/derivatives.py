"""Time derivatives of state functions along the closed loop, from the model.

Paper E's output function needs τ̇_d and τ̈_d, where τ_d = f(q, q̇, η); the cascaded design
needs the derivatives of its desired torque f(q, q̇). Both are obtained without differencing
past samples:

1. the link acceleration and jerk come from the elastic-joint model E(3a) with the measured
   motor state, q̈ = M⁻¹(K(θ − q) − C q̇ − g) and
   q⃛ = ∂q̈/∂q q̇ + ∂q̈/∂q̇ q̈ + M⁻¹ K (θ̇ − q̇)   (Pinocchio's ABA derivatives);
2. f is evaluated on the second-order Taylor curve of the state,
   c(h) = (q + h q̇ + h²/2 q̈,  q̇ + h q̈ + h²/2 q⃛,  η + h η̇ + h²/2 η̈),
   which has the trajectory's first and second derivatives at h = 0, so the central
   differences
       ḟ ≈ (f(c(h)) − f(c(−h))) / 2h,     f̈ ≈ (f(c(h)) − 2 f(c(0)) + f(c(−h))) / h²
   are O(h²) accurate (the curve's O(h³) deviation from the trajectory is odd in h and
   cancels to that order).

The default h = 1e-4 s balances the O(h²) truncation against the rounding of f̈ (ε|f|/h²) for
the closed-loop time scales here (tens of rad/s); tests compare with an independent
differentiation along a finely simulated trajectory.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from lc_envs.dynamics import RigidBodyModel

__all__ = ["link_acceleration_and_jerk", "taylor_derivatives"]


def link_acceleration_and_jerk(model: RigidBodyModel, stiffness: np.ndarray, q: np.ndarray, qdot: np.ndarray,
                               theta: np.ndarray, theta_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q̈, q⃛) of the link side of E(3) driven by the spring torque K(θ − q)."""
    qddot, dqdd_dq, dqdd_dv, m_inv = model.forward_dynamics_derivatives(q, qdot, stiffness * (theta - q))
    qdddot = dqdd_dq.dot(qdot) + dqdd_dv.dot(qddot) + m_inv.dot(stiffness * (theta_dot - qdot))
    return qddot.copy(), qdddot


def taylor_derivatives(
    f: Callable[..., np.ndarray],
    point: Sequence[np.ndarray],
    first: Sequence[np.ndarray],
    second: Sequence[np.ndarray],
    h: float,
    f0: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(f, ḟ, f̈) at ``point`` along the curve with the given first and second time derivatives.

    Args:
        f: function of the arguments in ``point``.
        point: the arguments (e.g. (q, q̇, η)).
        first: their time derivatives (q̇, q̈, η̇).
        second: their second time derivatives (q̈, q⃛, η̈).
        h: time step of the central differences [s].
        f0: f at ``point``, if the caller has it already.
    """
    if f0 is None:
        f0 = f(*point)
    half_h2 = 0.5 * h * h
    ahead, behind = [], []
    for p, d1, d2 in zip(point, first, second, strict=True):
        shift, bend = h * d1, p + half_h2 * d2
        ahead.append(bend + shift)
        behind.append(bend - shift)
    fp, fm = f(*ahead), f(*behind)
    return f0, (fp - fm) / (2.0 * h), (fp - 2.0 * f0 + fm) / (h * h)
