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

E(12b) is a spring-torque loop. With the desired spring torque τ_des = K(η − q) + τ_d the
torque error is τ̃ = K(θ − q) − τ_des, and since τ̈_des + K q̈ = K η̈ + τ̈_d, E(12b) is the
continuous law of :mod:`baselines.torque_loop` with full feedforward, the same loop the
cascaded design closes around its own τ_des. So the sampled realizations are that module's
(option ``discretization``):

- ``exact`` (the default): over the held period the motor–spring oscillator's sampled map
  is exact in closed form (with q̈ advanced by the model's q⃛), the sampled torque error is
  given the poles exp(λΔt) of E(15b), and the reference motion over the period (τ_des with
  its first two derivatives, which hold η̇ and η̈ of (12a)) is fed forward. At the samples
  τ̃ then follows the recurrence of E(15b)'s sampled solutions for any control period.
- ``zoh``: E(12b) evaluated at the sample and held. The held torque lags the one the
  continuous law would apply during the period, and the lagging spring torque injects
  energy: H settles above H_d by an amount first order in Δt (docs/paper-e.md).

The exact realization is the default because it is Paper E's design at the samples; the
offset of ``zoh`` is an artefact of the hold, not of the design (docs/paper-e.md compares
both against the control period). The virtual motor advances with its acceleration held,
η ← η + Δt η̇ + ½Δt² η̈, η̇ ← η̇ + Δt η̈ (the exact motion under the held η̈), in both.
η(0) = θ(0) (the virtual motor starts where the real one is), η̇(0) = 0.

q̄_x(η) (E(10)) is solved every tick by Newton's method warm-started from the previous
solution, with continuation from (η_d, q*) as the fallback
(:mod:`lc_envs.constrained_minimum`).

Nullspace base and α. The α terms of E(13) scale with the normalization of Z: v = N q̇
scales as 1/|Z|, the α torques as 1/|Z|². The nullspace decomposition uses the unit-norm Z
(:mod:`lc_envs.nullspace`); with ``z_normalization="cross"`` the α terms are computed with
the unnormalized generalized cross product of J's rows instead (|Z| ≈ 0.49 at q* on the
ElasticArm), α → α/|Z_cross|², which is the convention of a reader who takes Z as the cross
product the paper suggests. Nothing else in the law depends on the normalization.

Option ``identify_drive`` (beyond the paper): K and B are the description's until the motors'
momentum balance determines them (:mod:`baselines.drive_identification`); from then on the
potential U(η, q), the torque loop, the spring torque K(θ − q) that the adaptation balances
and η_d use the identified ones. η_d follows K, K(η_d − q*) = K₀(η_d,0 − q*): the springs
hold the links at q* with the gravity torque the description's set point holds them with
(unless a set point is given). With ``adaptation`` that torque is the estimate's, g_θ̂(q*),
from each change of the model on (:mod:`baselines.spring_drive`).
"""

from __future__ import annotations

import copy
import math

import numpy as np

from baselines.derivatives import link_acceleration_and_jerk, taylor_derivatives
from baselines.gains import ElasticGains
from baselines.spring_drive import SpringDriveController
from lc_envs.constrained_minimum import ConstrainedMinimizer, ConstrainedMinimumError
from lc_envs.potentials import ElasticPotential
from lc_envs.tasks import energy, kinetic_energy

__all__ = ["ElasticLimitCycleController"]


class ElasticLimitCycleController(SpringDriveController):
    """Paper E's dynamic state feedback: virtual motor η, input function τ_d, torque loop."""

    name = "elastic-lc"
    gains_class = ElasticGains
    state_attributes = ("eta", "eta_dot", "q_bar", "_q_bar_prev", "_tau_d_ddot_prev")
    plant_parts = ("q", "qdot", "theta", "theta_dot")

    def __init__(self, env, gains: ElasticGains | None = None, **overrides):
        super().__init__(env, gains, **overrides)
        plant = self._described(env)
        g = self.gains
        self.eta_d = plant.eta_d.copy() if g.eta_d is None else g.eta_d.copy()
        self._start_drive(plant)  # K, B and the torque loop, the description's
        self.potential = ElasticPotential(self.model, self.K, self.eta_d)
        self.minimizer = ConstrainedMinimizer(self.model, self.task.constraint)
        try:
            self.q_bar_d = self.minimizer.solve(self.potential, self.task.q_bar)  # q̄_x(η_d) on this model
        except ConstrainedMinimumError:
            raise ValueError(f"{self.name}: eta_d={self.eta_d.tolist()} rad has no constrained minimum q̄_x(η_d) on the "
                             f"submanifold near q̄ = {self.task.q_bar.tolist()}; choose a set point nearer the "
                             f"environment's η_d = {plant.eta_d.tolist()}") from None
        # η_d follows the springs and the adapted model unless a set point is given: K(η_d − q*) = g(q*)
        # holds the links at q* with the gravity torque of the description (whatever K is
        # identified), and of the estimate once the model adapts (baselines.spring_drive)
        self._held_torque = self.K * (self.eta_d - plant.task.q_bar)
        self.eta = self.eta_d.copy()
        self.eta_dot = np.zeros(len(self.eta_d))
        self.q_bar = self.q_bar_d.copy()
        self._q_bar_prev = self.q_bar
        self._tau_d_ddot_prev = np.full(len(self.K), np.nan)  # no previous tick yet

    def _save(self) -> tuple:
        # the solver's warm start (its last Jacobian) and the potential's η change with a tick too
        return super()._save() + (self.minimizer._jacobian_inverse, self.potential.eta)

    def _restore(self, saved: tuple) -> None:
        super()._restore(saved[:-2])
        self.minimizer._jacobian_inverse, self.potential.eta = saved[-2:]

    def _model_changed(self) -> None:
        super()._model_changed()
        if self._q_star is None:
            self.q_bar_d = self.minimizer.solve(self.potential, self.q_bar_d)
        else:  # the set point holds the links at q* with the estimate's gravity
            self._held_torque = self._holding_torque()
            self._drive_changed()

    def _drive_changed(self) -> None:
        if self._q_star is not None:  # the springs hold the links at q*, as the plant's η_d does
            self.eta_d = self._q_star + self._held_torque / self.K
        eta = self.potential.eta
        self.potential = ElasticPotential(self.model, self.K, self.eta_d)
        self.q_bar_d = self.minimizer.solve(self.potential, self.q_bar_d)
        self.potential.eta = eta

    # --- pieces of the control law ----------------------------------------------------------

    def input_function(self, q: np.ndarray, qdot: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """τ_d(q, q̇, η) of E(13) [N m]."""
        return self._input_function(self.task.nullspace.evaluate(q, qdot), eta)

    def _input_function(self, dec, eta: np.ndarray) -> np.ndarray:
        """τ_d of E(13) from the decomposition at (q, q̇) [N m]."""
        g, q = self.gains, dec.q
        xd, v = dec.xdot, dec.v
        grad_u = self.model.gravity(q) - self.K * (eta - q)  # ∇_q U(η, q)
        # J_Nᵀ [J^{+M}ᵀ ∇U; 0] = ∇U − Nᵀ Z∇U: the first line of E(13)
        f_x = -g.K_x.dot(dec.x) - g.D_x.dot(xd)
        f_n = -float(dec.Z.dot(grad_u))
        if g.alpha:  # α: energy from the constraint space to the nullspace, zero power
            alpha = self._alpha(dec)
            f_x = f_x - (alpha * v * v) * xd
            f_n += alpha * v * float(xd.dot(xd))
        return dec.task_torque(grad_u, f_x, f_n)

    def _alpha(self, dec) -> float:
        """α for the unit-norm Z of the decomposition (α/|Z_cross|² with ``z_normalization="cross"``)."""
        g = self.gains
        return g.alpha if g.z_normalization == "unit" else g.alpha / dec.Z_scale**2

    def alpha_torque(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """The α terms of τ_d alone, J_Nᵀ [[0, −α ẋ v], [α v ẋᵀ, 0]] [ẋ; v]; their power is zero."""
        dec = self.task.nullspace.evaluate(q, qdot, gamma=False)
        alpha, xd, v = self._alpha(dec), dec.xdot, dec.v
        return dec.J.T.dot(-alpha * v * v * xd) + dec.N * (alpha * v * float(xd.dot(xd)))

    def energy(self, q: np.ndarray, qdot: np.ndarray, eta: np.ndarray, q_bar: np.ndarray,
               mass_matrix: np.ndarray | None = None) -> float:
        """H of E(14) [J] for the controller state η with q̄ = q̄_x(η)."""
        self.potential.eta = eta
        m = self.model.mass_matrix(q) if mass_matrix is None else mass_matrix
        return energy(kinetic_energy(m, qdot), self.potential.value(q), self.potential.value(q_bar))

    def energy_estimate(self, obs: np.ndarray) -> float:
        """H of E(14) [J] at the state in ``obs`` with the current η and the last q̄_x(η)."""
        obs = self._checked(obs)
        return self.energy(obs[self.obs_slices["q"]], obs[self.obs_slices["qdot"]], self.eta, self.q_bar)

    def solve_q_bar(self, eta: np.ndarray) -> np.ndarray:
        """q̄_x(η), warm-started from the last two solutions (linear extrapolation)."""
        self.potential.eta = eta

        def along(s: float) -> None:
            self.potential.eta = self.eta_d + s * (eta - self.eta_d)

        guess = 2.0 * self.q_bar - self._q_bar_prev
        try:
            return self.minimizer.solve(self.potential, guess, continuation=(along, self.q_bar_d))
        except ConstrainedMinimumError as err:
            raise ConstrainedMinimumError(f"{self.name}: no constrained minimum q̄_x(η) for η = {eta.tolist()} rad, the "
                                          f"virtual motor driven far from η_d by the observed state (a start far "
                                          f"from the submanifold, or the observation of another plant?): {err}") from None

    def eta_acceleration(self, h_tilde: float, q: np.ndarray, q_bar: np.ndarray) -> np.ndarray:
        """η̈ from (12a)."""
        g = self.gains
        return (-g.K_H * h_tilde * self.K * (q_bar - q) - g.D_eta.dot(self.eta_dot)
                - g.K_eta.dot(self.eta - self.eta_d)) / self.B

    # --- policy -----------------------------------------------------------------------------

    def _reset(self, q: np.ndarray, qdot: np.ndarray, theta: np.ndarray, theta_dot: np.ndarray) -> None:
        self.eta = theta.copy()
        self.eta_dot = np.zeros_like(self.eta)
        self.q_bar = self._q_bar_prev = self.q_bar_d.copy()
        self._tau_d_ddot_prev = np.full(len(self.K), np.nan)
        self.minimizer.forget()

    def _fresh_copy(self) -> ElasticLimitCycleController:
        clone = super()._fresh_copy()
        # the solver keeps the last Jacobian and the potential its η: one of each per episode
        clone.minimizer, clone.potential = copy.copy(self.minimizer), copy.copy(self.potential)
        return clone

    def _act(self, q: np.ndarray, qdot: np.ndarray, theta: np.ndarray, theta_dot: np.ndarray, h_d: float,
             link_torque: np.ndarray | None) -> np.ndarray:
        g = self.gains
        q_bar = self.solve_q_bar(self.eta)
        dec = self.task.nullspace.evaluate(q, qdot)
        h = self.energy(q, qdot, self.eta, q_bar, dec.M)
        eta_ddot = self.eta_acceleration(h - h_d, q, q_bar)
        qddot, qdddot = link_acceleration_and_jerk(self.model, self.K, q, qdot, theta, theta_dot)
        tau_d, tau_d_dot, tau_d_ddot = taylor_derivatives(
            self.input_function, (q, qdot, self.eta), (qdot, qddot, self.eta_dot), (qddot, qdddot, eta_ddot),
            g.fd_step, f0=self._input_function(dec, self.eta))
        # the spring-torque loop E(12b) around τ_des = K(η − q) + τ_d
        k = self.K
        tau_s, tau_s_dot = k * (theta - q), k * (theta_dot - qdot)
        tau_des = k * (self.eta - q) + tau_d
        if link_torque is not None:  # held over the period: no derivatives
            tau_des = tau_des + link_torque
        tau_des_dot = k * (self.eta_dot - qdot) + tau_d_dot
        # τ⃛_des = −K q⃛ + τ⃛_d within the period (η is quadratic there); τ⃛_d by the backward
        # difference of τ̈_d, a third-order term: even a wrong one moves the prediction by Δt³/6
        tau_d_dddot = 0.0 if math.isnan(self._tau_d_ddot_prev[0]) else (tau_d_ddot - self._tau_d_ddot_prev) / self.dt
        tau_m = self.loop.command(tau_s, tau_s_dot, tau_des, tau_des_dot, k * (eta_ddot - qddot) + tau_d_ddot,
                                  tau_d_dddot - k * qdddot, qddot, qdddot)
        tau_tilde, tau_tilde_dot = tau_s - tau_des, tau_s_dot - tau_des_dot
        self._last = {"H": h, "eta": self.eta, "eta_dot": self.eta_dot, "q_bar": q_bar,
                      "tau_d": tau_d, "tau_d_dot": tau_d_dot, "tau_d_ddot": tau_d_ddot, "tau_tilde": tau_tilde,
                      "tau_tilde_dot": tau_tilde_dot}
        # advance (η, η̇) under the held η̈
        dt = self.dt
        self._q_bar_prev, self.q_bar = self.q_bar, q_bar
        self._tau_d_ddot_prev = tau_d_ddot
        self.eta = self.eta + dt * self.eta_dot + 0.5 * dt * dt * eta_ddot
        self.eta_dot = self.eta_dot + dt * eta_ddot
        return tau_m
