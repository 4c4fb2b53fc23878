"""``friction-lc``: Paper F (15)-(20), limit-cycle control with friction compensation.

Constraint space, dynamic sliding PID F(9), (15), (16), (18):

    s = ẋ + D_s x,   ṡ_d = −κ s_d,   σ̇ = sgn(s̃),   s̃ = s − s_d,   s_r = Q_s σ + s̃,
    ẋ_r = ẋ − s_r = −D_s x + s_d − Q_s σ,   ẍ_r = −D_s ẋ − κ s_d − Q_s sgn(s̃),
    f_x = Λx ẍ_r + Γx ẋ_r − K_s s_r,        with s_d(t0) = s(t0), σ(t0) = 0.

Nullspace, energy regulation with an adaptive friction estimate, in one consistent sign
convention (the paper's π̃ notation is not: (7), (19), (20c) and (20f) disagree):

    plant friction τ_f = Y(q̇) π,  Y = [diag(q̇), diag(sgn q̇)],  π = −[f_v; f_c] ≤ 0,
    f_n = −K_H H̃ v − Z ∇U − Z Y π̂,        dπ̂/dt = P Yᵀ Zᵀ H̃ v.

On the submanifold this gives Λn v̇ + (Γn + K_H H̃) v + Z∇U = Z Y e with e = π − π̂, hence
Ḣ = −K_H H̃ v² + v Z Y e and, for V_n = ½ (H̃² + eᵀ P⁻¹ e), V̇_n = −K_H v² H̃² ≤ 0 (checked
numerically in the tests). The torque is F(17): τ = g + J_Nᵀ([Γ-coupling] + [f_x; f_n]).

Sampled data: the internal state (s_d, σ, π̂) advances once per control period, s_d exactly
(s_d ← e^{−κΔt} s_d), σ and π̂ by explicit Euler.

Optional extension beyond the paper, ``projection=True``: after each update π̂ is projected
onto the dissipative set {π ≤ 0} (every friction coefficient ≥ 0). P is diagonal, so this is
the projection in the P⁻¹-metric of V_n, and since the true π lies in that convex set the
projection never increases eᵀP⁻¹e: V_n stays non-increasing while π̂ can no longer be driven
to "negative friction" by a large transient (a push that lifts H far above H_d).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from baselines.policy import AnalyticController
from baselines.task_space import task_space_torque
from lc_envs.nullspace import NullspaceTerms
from lc_envs.validation import as_scalar, as_vector

__all__ = ["FrictionCompensatedController"]


class FrictionCompensatedController(AnalyticController):
    """Paper F's controller.

    Gains: K_H [s/rad²] ≥ 0, κ [1/s] > 0, Q_s [1/s] > 0 (scalar or n−1), D_s [1/s] > 0 and
    K_s [N m s/rad] > 0 (n−1 diagonals), P (2n diagonal, > 0; viscous entries first).

    Args:
        pi_hat0: initial friction estimate π̂(0) (2n), default 0 (nothing known).
        projection: project π̂ onto π ≤ 0 after each update (see the module docstring).
    """

    name = "friction-lc"
    state_attributes = ("s_d", "sigma", "pi_hat")

    def __init__(self, env, *, K_H: float, kappa: float, Q_s, D_s, K_s, P, pi_hat0=0.0,
                 projection: bool = False, model_mass_scale: float | list[float] = 1.0):
        super().__init__(env, model_mass_scale)
        task = env.unwrapped.task
        n, m = self.model.nq, task.constraint.dim
        self.K_H = as_scalar(K_H, "K_H", low=0.0)
        self.kappa = as_scalar(kappa, "kappa", low=0.0, low_inclusive=False)
        self.Q_s = as_vector(Q_s, m, "Q_s", low=0.0, low_inclusive=False)
        self.D_s = as_vector(D_s, m, "D_s", low=0.0, low_inclusive=False)
        self.K_s = as_vector(K_s, m, "K_s", low=0.0, low_inclusive=False)
        self.P = as_vector(P, 2 * n, "P", low=0.0, low_inclusive=False)
        self.pi_hat0 = as_vector(pi_hat0, 2 * n, "pi_hat0")
        self.projection = bool(projection)
        self.nullspace = NullspaceTerms(self.model, task.constraint)
        self.potential, self.q_min, self.U_min = task.on_model(self.model)
        self._decay = np.exp(-self.kappa * self.dt)
        self.s_d = np.zeros(m)
        self.sigma = np.zeros(m)
        self.pi_hat = self.pi_hat0.copy()
        self._last: dict[str, Any] = {}

    def reset(self, obs: np.ndarray) -> None:
        parts = self.split(obs)
        x, jac = self.nullspace.constraint.value_jacobian(self.model, parts["q"])
        self.s_d = jac @ parts["qdot"] + self.D_s * x  # s_d(t0) = s(t0): s̃(t0) = 0
        self.sigma = np.zeros_like(self.s_d)
        self.pi_hat = self.pi_hat0.copy()
        self._last = {}

    def act(self, obs: np.ndarray) -> np.ndarray:
        parts = self.split(obs)
        q, qd, h_d = parts["q"], parts["qdot"], float(parts["H_d"][0])
        dec = self.nullspace.evaluate(q, qd)

        # constraint space: dynamic sliding PID
        s = dec.xdot + self.D_s * dec.x
        s_tilde = s - self.s_d
        sgn = np.sign(s_tilde)
        s_r = self.Q_s * self.sigma + s_tilde
        xdot_r = dec.xdot - s_r
        xddot_r = -self.D_s * dec.xdot - self.kappa * self.s_d - self.Q_s * sgn
        f_x = dec.Lambda_x @ xddot_r + dec.Gamma_x @ xdot_r - self.K_s * s_r

        # nullspace: energy regulation with adaptive friction compensation
        h_tilde = 0.5 * float(qd @ dec.M @ qd) + self.potential.value(q) - self.U_min - h_d
        zy = np.concatenate([dec.Z * qd, dec.Z * np.sign(qd)])  # (Z Y)ᵀ = Yᵀ Zᵀ
        f_n = -self.K_H * h_tilde * dec.v - float(dec.Z @ self.potential.gradient(q)) - float(zy @ self.pi_hat)
        tau = task_space_torque(dec, self.model.gravity(q), f_x, f_n)

        self._last = {"H": h_tilde + h_d, "v": dec.v, "s_tilde": s_tilde, "sigma": self.sigma.copy(),
                      "pi_hat": self.pi_hat.copy()}
        # advance the internal state over one control period
        self.s_d = self._decay * self.s_d
        self.sigma = self.sigma + self.dt * sgn
        self.pi_hat = self.pi_hat + self.dt * self.P * zy * (h_tilde * dec.v)
        if self.projection:
            np.minimum(self.pi_hat, 0.0, out=self.pi_hat)
        return tau

    def diagnostics(self) -> dict[str, Any]:
        return dict(self._last)
