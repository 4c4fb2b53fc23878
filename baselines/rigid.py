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

from typing import Any

import numpy as np

from baselines.policy import AnalyticController
from baselines.task_space import task_space_torque
from lc_envs.nullspace import NullspaceDecomposition, NullspaceTerms
from lc_envs.validation import as_matrix_spd, as_scalar

__all__ = ["RigidLimitCycleController"]


class RigidLimitCycleController(AnalyticController):
    """Paper F ref. [5]. Gains: K_H [s/rad²] (≥ 0), K_x, D_x ((n−1) x (n−1) SPD, or diagonals)."""

    name = "rigid-lc"

    def __init__(self, env, *, K_H: float, K_x, D_x, model_mass_scale: float | list[float] = 1.0):
        super().__init__(env, model_mass_scale)
        task = env.unwrapped.task
        m = task.constraint.dim
        self.K_H = as_scalar(K_H, "K_H", low=0.0)
        self.K_x = as_matrix_spd(K_x, m, "K_x")
        self.D_x = as_matrix_spd(D_x, m, "D_x")
        self.nullspace = NullspaceTerms(self.model, task.constraint)
        self.potential, self.q_min, self.U_min = task.on_model(self.model)
        self._last: dict[str, Any] = {}

    def reset(self, obs: np.ndarray) -> None:
        self._last = {}

    def energy(self, dec: NullspaceDecomposition) -> float:
        """H = ½ q̇ᵀ M q̇ + U(q) − U(q̄) with the controller's model [J]."""
        return 0.5 * float(dec.qd @ dec.M @ dec.qd) + self.potential.value(dec.q) - self.U_min

    def desired_torque(self, q: np.ndarray, qd: np.ndarray, H_d: float) -> np.ndarray:
        """τ(q, q̇) of the control law [N m] (also the cascaded design's τ_des)."""
        dec = self.nullspace.evaluate(q, qd)
        h_tilde = self.energy(dec) - H_d
        f_x = -self.K_x @ dec.x - self.D_x @ dec.xdot
        f_n = -self.K_H * h_tilde * dec.v - float(dec.Z @ self.potential.gradient(q))
        self._last = {"H": h_tilde + H_d, "v": dec.v}
        return task_space_torque(dec, self.model.gravity(q), f_x, f_n)

    def act(self, obs: np.ndarray) -> np.ndarray:
        parts = self.split(obs)
        return self.desired_torque(parts["q"], parts["qdot"], float(parts["H_d"][0]))

    def diagnostics(self) -> dict[str, Any]:
        return dict(self._last)
