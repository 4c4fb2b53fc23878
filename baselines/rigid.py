"""``rigid-lc``: the limit-cycle controller for rigid robots, Paper F's previous approach (its ref. [5]).

    τ = g + J_Nᵀ ( [[0, Γxn], [−Γxnᵀ, 0]] [ẋ; v] + [f_x; f_n] ),
    f_x = −K_x x − D_x ẋ,        f_n = −K_H H̃ v − Z ∇U,

gravity compensation, a PD on the constraint coordinates, energy regulation in the
nullspace and the power-conserving coupling F(25). On the submanifold the closed loop is
Λn v̇ + (Γn + K_H H̃) v + Z∇U = Z τ_ext, so Ḣ = −K_H H̃ v² + v Z τ_ext: without external
torques H → H_d; with friction nothing compensates it (Paper F Fig. 6).

It has no internal state. It is also the desired-torque generator of Paper E's cascaded
design (``baselines.cascaded``), where U is the gravity-and-spring potential U(η_d, q).
"""

from __future__ import annotations

import numpy as np

from baselines.gains import RigidGains
from baselines.policy import AnalyticController

__all__ = ["RigidLimitCycleController"]


class RigidLimitCycleController(AnalyticController):
    """Paper F ref. [5]: gravity compensation, PD on x, energy regulation in the nullspace."""

    name = "rigid-lc"
    gains_class = RigidGains

    def _reset(self, q: np.ndarray, qdot: np.ndarray) -> None:
        pass

    def desired_torque(self, q: np.ndarray, qdot: np.ndarray, H_d: float) -> np.ndarray:
        """τ(q, q̇) of the control law [N m] (also the cascaded design's τ_des)."""
        g = self.gains
        dec = self.task.nullspace.evaluate(q, qdot)
        h = self.task.energy(q, qdot, dec.M)
        f_x = -g.K_x.dot(dec.x) - g.D_x.dot(dec.xdot)
        f_n = -g.K_H * (h - H_d) * dec.v - float(dec.Z.dot(self.task.potential.gradient(q)))
        self._last = {"H": h, "v": dec.v}
        return dec.task_torque(self.model.gravity(q), f_x, f_n)

    def _act(self, q: np.ndarray, qdot: np.ndarray, H_d: float, link_torque: np.ndarray | None) -> np.ndarray:
        tau = self.desired_torque(q, qdot, H_d)
        return tau if link_torque is None else tau + link_torque
