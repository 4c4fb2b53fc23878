"""``cascaded``: Paper E Sec. V's comparison design, the rigid limit-cycle controller tracked
through the springs.

Outer loop: the rigid design (``rigid-lc``, Paper F ref. [5]) for the link side, with the
virtual potential U(η_d, q) − U(η_d, q̄_x(η_d)) (gravity and springs at the set point η_d),
gives the desired spring torque τ_des(q, q̇). Inner loop: the motors make the spring torque
τ_s = K(θ − q) track it. With B θ̈ = τ_m − τ_s,

    τ̈_s = a (τ_m − B q̈ − τ_s),   a = K B⁻¹,

and the continuous-time torque controllers of the three ``feedforward`` variants are

    none:   τ_m = τ_s + a⁻¹ (−K_τ e − D_τ τ̇_s)                       (PD on the torque error only)
    first:  τ_m = τ_s + a⁻¹ (−K_τ e − D_τ ė)                          (τ̇_des in the derivative)
    full:   τ_m = τ_s + a⁻¹ (τ̈_des + K q̈ − K_τ e − D_τ ė)            (exact: ë + D_τ ė + K_τ e = 0)

with e = τ_s − τ_des. Only ``full`` has error dynamics independent of the motion; ``none``
and ``first`` are driven by τ̈_des + K q̈ (and D_τ τ̇_des), which a high K_τ makes small.

Discretization: K_τ = 1e8 1/s² (10⁴ rad/s) cannot be sampled with a zero-order hold at the
1 ms control period (it needs Δt ≲ 1e-5 s: 4·10⁶ steps per 40 s episode, far beyond the
scenario's time budget). Instead the torque loop is discretized exactly, so that at the
samples each variant reproduces the closed loop of its continuous law:

- over one period with τ_m and q̈ held, the motor-spring dynamics is a linear oscillator of
  frequency ω = √a; its state X = (τ_s, τ̇_s) maps exactly as X_{k+1} = A X_k + b (τ_m − B q̈);
- the continuous variants have the closed loops ë + D_τ ė + K_τ e = d with
  d = 0 (full), −(τ̈_des + K q̈) (first), −(τ̈_des + K q̈ + D_τ τ̇_des) (none), whose exact
  sampled solution for d held over the period is E_{k+1} = Φ E_k + Γ d, E = (e, ė);
- the controller places the poles of the sampled error at those of Φ, exp(λΔt) for the roots
  of λ² + D_τ λ + K_τ (Ackermann), and feeds forward Γ d and the reference's motion over the
  period, R_{k+1} − A R_k with R = (τ_des, τ̇_des) extrapolated to second order (least squares
  on b, the one direction a held input can move).

So the implementation uses the model's τ̇_des, τ̈_des and q̈ in every variant, to predict
what the continuous loop would do between samples; the variants differ in what the
continuous controller compensates. As Δt → 0 each tends to its continuous law (tested
against a ten times shorter control period), and with ``full`` the sampled error decays at
the continuous rate for any gains. Like the paper's simulation, this design assumes no
torque limit: at K_τ = 1e8 the first milliseconds need motor torques of order 1e5 N m.

τ̇_des and τ̈_des come from the model along the Taylor curve (:mod:`baselines.derivatives`).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from baselines.derivatives import link_acceleration_and_jerk, taylor_derivatives
from baselines.gains import CascadedGains, RigidGains
from baselines.policy import AnalyticController
from baselines.rigid import RigidLimitCycleController

__all__ = ["CascadedController", "FEEDFORWARD_VARIANTS", "exact_torque_loop"]

FEEDFORWARD_VARIANTS = ("none", "first", "full")


def exact_torque_loop(a: float, dt: float, k_tau: float, d_tau: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, b, L, Γ) of one joint's exactly discretized torque loop.

    A, b: X_{k+1} = A X_k + b w for X = (τ_s, τ̇_s), τ̈_s = a (w − τ_s), w held over dt;
    L: state feedback w = −L E placing eig(A − b L) at exp(λ_{1,2} dt), λ² + D_τ λ + K_τ = 0;
    Γ: forced response of the target loop ë + D_τ ė + K_τ e = d to d held over dt.
    """
    omega = np.sqrt(a)
    c, s = np.cos(omega * dt), np.sin(omega * dt)
    a_mat = np.array([[c, s / omega], [-omega * s, c]])
    b = np.array([1.0 - c, omega * s])
    target = np.array([[0.0, 1.0], [-k_tau, -d_tau]])
    phi = scipy.linalg.expm(target * dt)
    gamma = np.linalg.solve(target, (phi - np.eye(2)) @ np.array([0.0, 1.0]))
    ctrb = np.column_stack([b, a_mat @ b])
    char = a_mat @ a_mat - np.trace(phi) * a_mat + np.linalg.det(phi) * np.eye(2)
    gain = np.array([0.0, 1.0]) @ np.linalg.solve(ctrb, char)
    return a_mat, b, gain, gamma


class CascadedController(AnalyticController):
    """Paper E Sec. V: the rigid limit-cycle design tracked through the springs by a torque loop."""

    name = "cascaded"
    gains_class = CascadedGains

    def __init__(self, env, gains: CascadedGains | None = None, **overrides):
        super().__init__(env, gains, **overrides)
        plant = env.unwrapped
        g = self.gains
        self.K = plant.stiffness.copy()
        self.B = plant.motor_inertia.copy()
        self.rigid = RigidLimitCycleController(
            env, RigidGains(K_H=g.K_H, K_x=g.K_x, D_x=g.D_x, model_mass_scale=g.model_mass_scale))
        self.model = self.rigid.model
        loops = [exact_torque_loop(k / b, self.dt, kt, dt_) for k, b, kt, dt_ in
                 zip(self.K, self.B, g.K_tau, g.D_tau, strict=True)]
        self._A = np.array([lp[0] for lp in loops])  # (n, 2, 2)
        self._b = np.array([lp[1] for lp in loops])  # (n, 2)
        self._L = np.array([lp[2] for lp in loops])  # (n, 2)
        self._Gamma = np.array([lp[3] for lp in loops])  # (n, 2)
        self._bb = np.einsum("ij,ij->i", self._b, self._b)
        self._h_d = 0.0

    def reset(self, obs: np.ndarray) -> None:
        self._last = {}

    def _desired(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        return self.rigid.desired_torque(q, qdot, self._h_d)

    def _desired_and_derivatives(self, q, qdot, qddot, qdddot) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """τ_des, τ̇_des, τ̈_des and the rigid design's H at the current state."""
        energies = []

        def f(q_, qdot_):
            tau = self._desired(q_, qdot_)
            energies.append(self.rigid.diagnostics()["H"])
            return tau

        tau, tau_dot, tau_ddot = taylor_derivatives(f, (q, qdot), (qdot, qddot), (qddot, qdddot),
                                                    self.gains.fd_step)
        return tau, tau_dot, tau_ddot, energies[0]  # the first evaluation is at the current state

    def act(self, obs: np.ndarray) -> np.ndarray:
        p = self.split(obs)
        q, qdot, theta, theta_dot = p["q"], p["qdot"], p["theta"], p["theta_dot"]
        self._h_d = self.desired_energy(obs)
        dt = self.dt
        qddot, qdddot = link_acceleration_and_jerk(self.model, self.K, q, qdot, theta, theta_dot)
        tau_des, tau_des_dot, tau_des_ddot, h = self._desired_and_derivatives(q, qdot, qddot, qdddot)
        # forcing of the continuous variant's error dynamics ë + D_τ ė + K_τ e = d
        if self.gains.feedforward == "full":
            d = np.zeros_like(q)
        else:
            d = -(tau_des_ddot + self.K * qddot)
            if self.gains.feedforward == "none":
                d = d - self.gains.D_tau * tau_des_dot
        ref = np.column_stack([tau_des, tau_des_dot])
        ref_next = np.column_stack([tau_des + dt * tau_des_dot + 0.5 * dt * dt * tau_des_ddot,
                                    tau_des_dot + dt * tau_des_ddot])
        error = np.column_stack([self.K * (theta - q), self.K * (theta_dot - qdot)]) - ref
        wanted = self._Gamma * d[:, None] + ref_next - np.einsum("nij,nj->ni", self._A, ref)
        tau_m = self.B * qddot + np.einsum("ni,ni->n", self._b, wanted) / self._bb \
            - np.einsum("ni,ni->n", self._L, error)
        self._last = {"H": h, "tau_des": tau_des, "tau_error": error[:, 0]}
        return tau_m

