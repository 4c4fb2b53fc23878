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

Extensions beyond the paper, for a robot whose description states its friction (the defaults
on ``Arm-v0``; ``FrictionArm-v0`` runs Paper F's law, where the friction is unknown):

- ``friction_prior="description"``: π̂(0) = −[f_v; f_c] of the description the model comes
  from (URDF ``<dynamics damping friction>``, MJCF ``damping`` and ``frictionloss``), so the
  law compensates the stated friction from the first tick and π̂ adapts the deviation from it
  (V_n's e = π − π̂ starts at the description's error, not at π); ``"zero"`` is Paper F's
  π̂(0) = 0, and ``pi_hat0`` gives any other start.
- ``compensation="constraint"``: the friction of the motion along the submanifold,
  τ_n = −Y(Zᵀ v) min(π̂, 0), also in the constraint space: τ += τ_n − Nᵀ (Z τ_n), its
  constraint-space share J^{+M}ᵀ τ_n (the nullspace share is f_n's −Z Y π̂, unchanged). On the
  cycle the moving joints' friction has a component along x, a disturbance the sliding PID
  otherwise carries. Only the estimate's dissipative part: an entry of π̂ beyond zero is not
  friction but a model error the energy balance has put there (a payload, wrong masses), and
  along x it is a disturbance.
  It is a feedforward of the cycle's own motion, not a feedback on ẋ: compensating −Y(q̇) π̂
  on every joint cancels the physical damping of x with a sampled force, which on a light,
  strongly damped link (f_v Δt / M_ii ≫ 1) is unstable; at the reference velocity q̇_r of the
  sliding PID it is too (docs/robots.md).
- ``K_b > 0``: a breakaway force along the nullspace while the model measures an energy
  deficit (the gate g of :mod:`baselines.energy_gate`, 0 within 10 % of H_d),
  f_n += K_b g sgn⁺(v) Σ_i |Z_i| max(−π̂_c,i, 0), sgn⁺(0) = +1: K_b times the estimated Coulomb
  friction along the nullspace (the estimate's dissipative part, as above), with the motion.
  The pumping force −K_H H̃ v and the Coulomb compensation sgn(q̇) vanish on an arm that
  static friction holds at rest (and at q̄ there is no potential force either); this one does
  not. It raises H at the rate |v| times the force, so the gate closes before H_d, and on the
  cycle the law is Paper F's, with its V_n.

With the description's friction compensated and the motion ∝ Zᵀ v on the cycle, the three
act where a robot's own friction would take most of H_d per period (docs/robots.md).

Optional extension beyond the paper, ``projection=True``: after each update π̂ is projected
onto the dissipative set {π ≤ 0} (every friction coefficient ≥ 0). P is diagonal, so this is
the projection in the P⁻¹-metric of V_n, and since the true π lies in that convex set the
projection never increases eᵀP⁻¹e: V_n stays non-increasing while π̂ can no longer be driven
to "negative friction" by a large transient (a push that lifts H far above H_d).
"""

from __future__ import annotations

import numpy as np

from baselines.energy_gate import deficit_gate
from baselines.gains import FrictionGains
from baselines.policy import AnalyticController, described_plant

__all__ = ["FrictionCompensatedController"]


class FrictionCompensatedController(AnalyticController):
    """Paper F's controller: dynamic sliding PID on x, adaptive friction compensation in the
    nullspace (and, as options, from the description's friction, in the constraint space too,
    with a breakaway force: module docstring)."""

    name = "friction-lc"
    gains_class = FrictionGains
    state_attributes = ("s_d", "sigma", "pi_hat")

    def __init__(self, env, gains: FrictionGains | None = None, **overrides):
        super().__init__(env, gains, **overrides)
        m = self.task.constraint.dim
        self._decay = np.exp(-self.gains.kappa * self.dt)
        self.s_d = np.zeros(m)
        self.sigma = np.zeros(m)
        given = self.gains.pi_hat0
        if given is not None:
            prior = given
        elif self.gains.friction_prior == "description":
            prior = described_plant(env.unwrapped, self.gains.model).friction_parameters
        else:
            prior = np.zeros(2 * self.task.q_bar.size)
        #: π̂(0)
        self.pi_prior = np.array(prior, dtype=float)
        self.pi_prior.setflags(write=False)
        self.pi_hat = self.pi_prior.copy()

    def _reset(self, q: np.ndarray, qdot: np.ndarray) -> None:
        x, jac = self.task.constraint.value_jacobian(self.model, q)
        self.s_d = jac.dot(qdot) + self.gains.D_s * x  # s_d(t0) = s(t0): s̃(t0) = 0
        self.sigma = np.zeros_like(self.s_d)
        self.pi_hat = self.pi_prior.copy()

    def _act(self, q: np.ndarray, qdot: np.ndarray, h_d: float, link_torque: np.ndarray | None) -> np.ndarray:
        g = self.gains
        dec = self.task.nullspace.evaluate(q, qdot)

        # constraint space: dynamic sliding PID
        s = dec.xdot + g.D_s * dec.x
        s_tilde = s - self.s_d
        sgn = np.sign(s_tilde)
        s_r = g.Q_s * self.sigma + s_tilde
        xdot_r = dec.xdot - s_r
        xddot_r = -g.D_s * dec.xdot - g.kappa * self.s_d - g.Q_s * sgn
        f_x = dec.Lambda_x_times(xddot_r) - g.K_s * s_r  # + Γx ẋ_r, added by task_torque

        # nullspace: energy regulation with adaptive friction compensation
        n = qdot.size
        h = self.task.energy(q, qdot, dec.M)
        h_tilde = h - h_d
        zy = np.concatenate([dec.Z * qdot, dec.Z * np.sign(qdot)])  # (Z Y)ᵀ = Yᵀ Zᵀ
        f_n = (-g.K_H * h_tilde * dec.v - float(dec.Z.dot(self.task.potential.gradient(q)))
               - float(zy.dot(self.pi_hat)))
        gate = deficit_gate(h, h_d) if g.K_b > 0.0 else 0.0
        if gate > 0.0:  # breakaway: K_b g sgn⁺(v) Σ|Z_i| max(−π̂_c,i, 0)
            f_n += g.K_b * gate * (1.0 if dec.v >= 0.0 else -1.0) * float(np.abs(dec.Z).dot(np.maximum(-self.pi_hat[n:], 0.0)))
        tau0 = self.model.gravity(q)
        if g.compensation == "constraint":  # τ_n = −Y(Zᵀ v) min(π̂, 0) less its nullspace share (f_n has it)
            qdot_n = dec.Z * dec.v
            pi_f = np.minimum(self.pi_hat, 0.0)
            tau_n = -(qdot_n * pi_f[:n] + np.sign(qdot_n) * pi_f[n:])
            tau0 = tau0 + tau_n
            f_n -= float(dec.Z.dot(tau_n))
        tau = dec.task_torque(tau0, f_x, f_n, xdot_r=xdot_r)

        self._last = {"H": h, "v": dec.v, "s_tilde": s_tilde, "sigma": self.sigma, "pi_hat": self.pi_hat}
        # advance the internal state over one control period (new arrays: diagnostics keep the old)
        self.s_d = self._decay * self.s_d
        self.sigma = self.sigma + self.dt * sgn
        pi_hat = self.pi_hat + self.dt * g.P * zy * (h_tilde * dec.v)
        self.pi_hat = np.minimum(pi_hat, 0.0) if g.projection else pi_hat
        return tau if link_torque is None else tau + link_torque
