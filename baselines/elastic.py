"""``elastic-lc``: Paper E (12)-(14), energy-based limit-cycle control of an elastic-joint arm.

Controller state (η, η̇), a virtual motor that acts as a rest-length adjustment of the springs:

    (12a)  B η̈ + K_H H̃ K (q̄_x(η) − q) + D_η η̇ + K_η η̃ = 0,                      η̃ = η − η_d
    (12b)  τ_m = K(θ − q) − K_H H̃ K(q̄_x(η) − q) − D_η η̇ − K_η η̃
                 + B K⁻¹ (τ̈_d − D_τ τ̃̇ − K_τ τ̃),                                τ̃ = K(θ − η) − τ_d
    (13)   τ_d = Jᵀ (J^{+M}ᵀ (g − K(η − q)) − K_x x − D_x ẋ + Γxn v − α ẋ v²)
                 + Nᵀ (−Γxnᵀ ẋ + α v ẋᵀẋ)
    (14)   H = ½ q̇ᵀ M q̇ + U(η, q) − U(η, q̄_x(η)),      U(η, q) = U_g(q) + ½ (η − q)ᵀ K (η − q)

E(12b) as printed has τ̇_d; the derivation needs τ̈_d. With B θ̈ = τ_m − K(θ − q) (E(3b)),

    τ̃̈ = K(θ̈ − η̈) − τ̈_d = K B⁻¹ (τ_m − K(θ − q)) − K η̈ − τ̈_d,

and the τ_m above gives exactly τ̃̈ + D_τ τ̃̇ + K_τ τ̃ = 0, E(15b) (the first three terms of
τ_m are B η̈ by (12a)). τ̇_d and τ̈_d come from the model (:mod:`baselines.derivatives`):
q̈ and q⃛ from E(3a) with the measured θ, θ̇, and η̈ from (12a).

q̄_x(η) (E(10)) is solved every tick by Newton's method warm-started from the previous
solution, with continuation from (η_d, q*) as the fallback
(:mod:`lc_envs.constrained_minimum`).

Sampled data: τ_m is held over the control period and the controller state advances with
its acceleration held, η ← η + Δt η̇ + ½Δt² η̈, η̇ ← η̇ + Δt η̈ (the exact motion under the held
η̈). η(0) = θ(0) (the virtual motor starts where the real one is), η̇(0) = 0.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from baselines.derivatives import link_acceleration_and_jerk, taylor_derivatives
from baselines.policy import AnalyticController
from lc_envs.constrained_minimum import ConstrainedMinimizer
from lc_envs.nullspace import NullspaceTerms
from lc_envs.potentials import ElasticPotential
from lc_envs.validation import as_matrix_spd, as_scalar, as_vector

__all__ = ["ElasticLimitCycleController"]


class ElasticLimitCycleController(AnalyticController):
    """Paper E's dynamic state feedback.

    Gains (diagonals or SPD matrices): K_x, D_x ((n−1)), K_τ [1/s²], D_τ [1/s],
    K_η [N m/rad], D_η [N m s/rad] (n); K_H [1/J] ≥ 0; α ≥ 0.

    Args:
        eta_d: the set point η_d [rad] (default: the environment's, η_d = q* + K⁻¹ g(q*)).
        fd_step: step h [s] of the Taylor-curve differences for τ̇_d, τ̈_d.
    """

    name = "elastic-lc"
    state_attributes = ("eta", "eta_dot", "q_bar", "_q_bar_prev")

    def __init__(self, env, *, K_x, D_x, K_tau, D_tau, K_eta, D_eta, K_H: float, alpha: float = 0.0,
                 eta_d=None, fd_step: float = 1e-4, model_mass_scale: float | list[float] = 1.0):
        super().__init__(env, model_mass_scale)
        base = env.unwrapped
        task = base.task
        n, m = self.model.nq, task.constraint.dim
        self.K_x = as_matrix_spd(K_x, m, "K_x")
        self.D_x = as_matrix_spd(D_x, m, "D_x")
        self.K_tau = as_matrix_spd(K_tau, n, "K_tau")
        self.D_tau = as_matrix_spd(D_tau, n, "D_tau")
        self.K_eta = as_matrix_spd(K_eta, n, "K_eta")
        self.D_eta = as_matrix_spd(D_eta, n, "D_eta")
        self.K_H = as_scalar(K_H, "K_H", low=0.0)
        self.alpha = as_scalar(alpha, "alpha", low=0.0)
        self.fd_step = as_scalar(fd_step, "fd_step", low=0.0, low_inclusive=False)
        self.eta_d = as_vector(base.eta_d if eta_d is None else eta_d, n, "eta_d")
        self.K = base.stiffness.copy()  # springs and motors are the plant's (no mismatch there)
        self.B = base.motor_inertia.copy()
        self.nullspace = NullspaceTerms(self.model, task.constraint)
        self.potential = ElasticPotential(self.model, self.K, self.eta_d)
        self.minimizer = ConstrainedMinimizer(self.model, task.constraint)
        self.q_bar_d = self.minimizer.solve(self.potential, task.q_min)  # q̄_x(η_d) on this model
        self.eta = self.eta_d.copy()
        self.eta_dot = np.zeros(n)
        self.q_bar = self.q_bar_d.copy()
        self._q_bar_prev = self.q_bar
        self._last: dict[str, Any] = {}

    # --- pieces of the control law ----------------------------------------------------------

    def input_function(self, q: np.ndarray, qd: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """τ_d(q, q̇, η) of E(13) [N m]."""
        dec = self.nullspace.evaluate(q, qd)
        xd, v = dec.xdot, dec.v
        top = dec.J_pinv.T @ (self.model.gravity(q) - self.K * (eta - q)) - self.K_x @ dec.x - self.D_x @ xd \
            + dec.Gamma_xn * v - self.alpha * v * v * xd
        bottom = -float(dec.Gamma_xn @ xd) + self.alpha * v * float(xd @ xd)
        return dec.J.T @ top + dec.N * bottom

    def alpha_torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The α terms of τ_d alone, J_Nᵀ [[0, −α ẋ v], [α v ẋᵀ, 0]] [ẋ; v]; their power is zero."""
        dec = self.nullspace.evaluate(q, qd, gamma=False)
        xd, v = dec.xdot, dec.v
        return dec.J.T @ (-self.alpha * v * v * xd) + dec.N * (self.alpha * v * float(xd @ xd))

    def energy(self, q: np.ndarray, qd: np.ndarray, eta: np.ndarray, q_bar: np.ndarray) -> float:
        """H of E(14) [J] for the controller state η with q̄ = q̄_x(η)."""
        self.potential.eta = eta
        return 0.5 * float(qd @ self.model.mass_matrix(q) @ qd) + self.potential.value(q) - self.potential.value(q_bar)

    def solve_q_bar(self, eta: np.ndarray) -> np.ndarray:
        """q̄_x(η), warm-started from the last two solutions (linear extrapolation)."""
        self.potential.eta = eta

        def along(s: float) -> None:
            self.potential.eta = self.eta_d + s * (eta - self.eta_d)

        guess = 2.0 * self.q_bar - self._q_bar_prev
        q_bar = self.minimizer.solve(self.potential, guess, continuation=(along, self.q_bar_d))
        self._q_bar_prev = self.q_bar
        return q_bar

    def eta_acceleration(self, h_tilde: float, q: np.ndarray, q_bar: np.ndarray) -> np.ndarray:
        """η̈ from (12a)."""
        return (-self.K_H * h_tilde * self.K * (q_bar - q) - self.D_eta @ self.eta_dot
                - self.K_eta @ (self.eta - self.eta_d)) / self.B

    # --- policy -----------------------------------------------------------------------------

    def reset(self, obs: np.ndarray) -> None:
        parts = self.split(obs)
        self.eta = parts["theta"].copy()
        self.eta_dot = np.zeros_like(self.eta)
        self.q_bar = self._q_bar_prev = self.q_bar_d.copy()
        self._last = {}

    def act(self, obs: np.ndarray) -> np.ndarray:
        p = self.split(obs)
        q, qd, theta, theta_dot, h_d = p["q"], p["qdot"], p["theta"], p["theta_dot"], float(p["H_d"][0])
        self.q_bar = q_bar = self.solve_q_bar(self.eta)
        h = self.energy(q, qd, self.eta, q_bar)
        eta_ddot = self.eta_acceleration(h - h_d, q, q_bar)
        qdd, qddd = link_acceleration_and_jerk(self.model, self.K, q, qd, theta, theta_dot)
        tau_d, tau_d_dot, tau_d_ddot = taylor_derivatives(
            self.input_function, (q, qd, self.eta), (qd, qdd, self.eta_dot), (qdd, qddd, eta_ddot), self.fd_step)
        tau_tilde = self.K * (theta - self.eta) - tau_d
        tau_tilde_dot = self.K * (theta_dot - self.eta_dot) - tau_d_dot
        tau_m = self.K * (theta - q) + self.B * eta_ddot \
            + self.B / self.K * (tau_d_ddot - self.D_tau @ tau_tilde_dot - self.K_tau @ tau_tilde)
        self._last = {"H": h, "eta": self.eta.copy(), "eta_dot": self.eta_dot.copy(), "q_bar": q_bar,
                      "tau_d": tau_d, "tau_d_dot": tau_d_dot, "tau_d_ddot": tau_d_ddot, "tau_tilde": tau_tilde,
                      "tau_tilde_dot": tau_tilde_dot}
        # advance (η, η̇) under the held η̈
        dt = self.dt
        self.eta = self.eta + dt * self.eta_dot + 0.5 * dt * dt * eta_ddot
        self.eta_dot = self.eta_dot + dt * eta_ddot
        return tau_m

    def diagnostics(self) -> dict[str, Any]:
        return dict(self._last)
