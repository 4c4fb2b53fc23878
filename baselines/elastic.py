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

import numpy as np

from baselines.derivatives import link_acceleration_and_jerk, taylor_derivatives
from baselines.gains import ElasticGains
from baselines.policy import AnalyticController
from lc_envs.constrained_minimum import ConstrainedMinimizer
from lc_envs.potentials import ElasticPotential
from lc_envs.tasks import energy

__all__ = ["ElasticLimitCycleController"]


class ElasticLimitCycleController(AnalyticController):
    """Paper E's dynamic state feedback: virtual motor η, input function τ_d, torque loop."""

    name = "elastic-lc"
    gains_class = ElasticGains
    state_attributes = ("eta", "eta_dot", "q_bar", "_q_bar_prev")

    def __init__(self, env, gains: ElasticGains | None = None, **overrides):
        super().__init__(env, gains, **overrides)
        plant = env.unwrapped
        g = self.gains
        self.eta_d = plant.eta_d.copy() if g.eta_d is None else g.eta_d.copy()
        self.K = plant.stiffness.copy()  # springs and motors are the plant's (no mismatch there)
        self.B = plant.motor_inertia.copy()
        self.potential = ElasticPotential(self.model, self.K, self.eta_d)
        self.minimizer = ConstrainedMinimizer(self.model, self.task.constraint)
        self.q_bar_d = self.minimizer.solve(self.potential, self.task.q_bar)  # q̄_x(η_d) on this model
        self.eta = self.eta_d.copy()
        self.eta_dot = np.zeros(len(self.eta_d))
        self.q_bar = self.q_bar_d.copy()
        self._q_bar_prev = self.q_bar

    # --- pieces of the control law ----------------------------------------------------------

    def input_function(self, q: np.ndarray, qdot: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """τ_d(q, q̇, η) of E(13) [N m]."""
        g = self.gains
        dec = self.task.nullspace.evaluate(q, qdot)
        xd, v = dec.xdot, dec.v
        top = dec.J_pinv.T @ (self.model.gravity(q) - self.K * (eta - q)) - g.K_x @ dec.x - g.D_x @ xd \
            + dec.Gamma_xn * v - g.alpha * v * v * xd
        bottom = -float(dec.Gamma_xn @ xd) + g.alpha * v * float(xd @ xd)
        return dec.J.T @ top + dec.N * bottom

    def alpha_torque(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """The α terms of τ_d alone, J_Nᵀ [[0, −α ẋ v], [α v ẋᵀ, 0]] [ẋ; v]; their power is zero."""
        alpha = self.gains.alpha
        dec = self.task.nullspace.evaluate(q, qdot, gamma=False)
        xd, v = dec.xdot, dec.v
        return dec.J.T @ (-alpha * v * v * xd) + dec.N * (alpha * v * float(xd @ xd))

    def energy(self, q: np.ndarray, qdot: np.ndarray, eta: np.ndarray, q_bar: np.ndarray) -> float:
        """H of E(14) [J] for the controller state η with q̄ = q̄_x(η)."""
        self.potential.eta = eta
        return energy(self.model.mass_matrix(q), qdot, self.potential.value(q), self.potential.value(q_bar))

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
        g = self.gains
        return (-g.K_H * h_tilde * self.K * (q_bar - q) - g.D_eta @ self.eta_dot
                - g.K_eta @ (self.eta - self.eta_d)) / self.B

    # --- policy -----------------------------------------------------------------------------

    def reset(self, obs: np.ndarray) -> None:
        parts = self.split(obs)
        self.eta = parts["theta"].copy()
        self.eta_dot = np.zeros_like(self.eta)
        self.q_bar = self._q_bar_prev = self.q_bar_d.copy()
        self._last = {}

    def act(self, obs: np.ndarray) -> np.ndarray:
        g = self.gains
        p = self.split(obs)
        q, qdot, theta, theta_dot, h_d = p["q"], p["qdot"], p["theta"], p["theta_dot"], self.desired_energy(obs)
        self.q_bar = q_bar = self.solve_q_bar(self.eta)
        h = self.energy(q, qdot, self.eta, q_bar)
        eta_ddot = self.eta_acceleration(h - h_d, q, q_bar)
        qddot, qdddot = link_acceleration_and_jerk(self.model, self.K, q, qdot, theta, theta_dot)
        tau_d, tau_d_dot, tau_d_ddot = taylor_derivatives(
            self.input_function, (q, qdot, self.eta), (qdot, qddot, self.eta_dot), (qddot, qdddot, eta_ddot),
            g.fd_step)
        tau_tilde = self.K * (theta - self.eta) - tau_d
        tau_tilde_dot = self.K * (theta_dot - self.eta_dot) - tau_d_dot
        tau_m = self.K * (theta - q) + self.B * eta_ddot \
            + self.B / self.K * (tau_d_ddot - g.D_tau * tau_tilde_dot - g.K_tau * tau_tilde)
        self._last = {"H": h, "eta": self.eta.copy(), "eta_dot": self.eta_dot.copy(), "q_bar": q_bar,
                      "tau_d": tau_d, "tau_d_dot": tau_d_dot, "tau_d_ddot": tau_d_ddot, "tau_tilde": tau_tilde,
                      "tau_tilde_dot": tau_tilde_dot}
        # advance (η, η̇) under the held η̈
        dt = self.dt
        self.eta = self.eta + dt * self.eta_dot + 0.5 * dt * dt * eta_ddot
        self.eta_dot = self.eta_dot + dt * eta_ddot
        return tau_m
