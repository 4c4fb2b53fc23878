"""Adaptation of a controller's model from the energy balance of the measured motion.

A controller whose model masses are wrong regulates its model's energy, not the plant's, and
mis-compensates gravity. This estimator corrects the model online from what a robot's
controller measures: the sensed joint state and its own commands. Nothing of the plant's
energy or parameters enters.

**Parameters.** One scale θ_i per link of the controller's prior model (its mass, first
moment and rotational inertia together: a change of the link's density), so that the link
energy is linear in θ:

    E(q, q̇; θ) = Σ_i θ_i E_i(q, q̇),      E_i = T_i + U_g,i  (link i's kinetic and gravitational
                                                           energy in the prior model),

with E_i from Pinocchio's kinetic- and potential-energy regressors contracted with the prior
model's dynamic parameters. On the rigid-joint arms the plant's joint friction joins as
nuisance parameters π = (π_v, π_c) ≤ 0 (τ_f = π_v ∘ q̇ + π_c ∘ sgn q̇, Paper F's convention).

**Energy balance over a window** [t_a, t_b] (no accelerations needed):

    Σ_i θ_i (E_i(t_b) − E_i(t_a)) − π_vᵀ ∫ q̇∘q̇ dt − π_cᵀ ∫ |q̇| dt = ∫ q̇ᵀ τ_link dt,

with τ_link the torque the drive applies to the links: the held command u on a rigid-joint
arm (over a tick uᵀ ∫ q̇ dt, by the trapezoid of the measured q̇: uᵀ Δq would be exact, but
under measurement noise the command of a feedback law is correlated with the noise of q at
the tick, a bias of order gain · σ² per tick), the spring torque K(θ_m − q) of the measured
motor and link angles on an elastic-joint arm (Paper E (3a); springs and motor inertias are
known), a smooth power integrated by Simpson's rule over the window's samples (the
trapezoid's error, ∝ Δt² times the spring power's curvature, is the balance's largest term
on a nominal model: 4e-5 J per 0.1 s window against 2e-9 J with Simpson, at 1 kHz).
∫ |q̇| dt is Σ |Δq| (exact while q̇ keeps its sign over a tick).

**Estimate.** Each window adds one row r θ = b to a regularized least-squares problem
(the posterior mean under a Gaussian prior):

    θ̂ = argmin Σ_k (r_k θ − b_k)² / σ_b,k² + (θ − 1)ᵀ Σ_θ⁻¹ (θ − 1) + ‖π‖² / σ_π².

The prior is the controller's model: θ = s 1 + δ with a common scale s of standard
deviation σ = ``adaptation_prior`` and each link's own deviation δ_i of standard deviation
:data:`LINK_SPREAD` σ (Σ_θ = σ² (11ᵀ + 0.04 I)), and no friction (σ_π = 1 N m s/rad, N m).
A common error of all links is learned from the first windows; a link's own error needs the
data to outweigh the tighter prior, which it does where the cycle excites that link apart
from the others. σ_b,k² is the larger of ``adaptation_noise``² and the mean square of the
windows' prediction errors so far: under measurement noise (which enters both sides of the
balance) the data weigh less, and the estimate stays nearer the prior.

solved from the accumulated normal equations at the end of every window, then bounded:
θ̂ ∈ [0.5, 2] (:data:`SCALE_BOUNDS`), π̂ ≤ 0.

**Excitation.** A limit cycle is a 1-D motion: the rows span only the combinations of link
energies that vary along it (on FrictionArm the free joint and the joint coupled to it; a
link that does not move relative to gravity or to the base along the orbit is not seen).
The prior holds every unexcited combination at the model's value, so the estimate moves
only where the data says so; what the controller needs on the cycle, the energy along the
orbit and the gravity on the submanifold, is what the cycle excites. At rest the balance
says nothing (no motion, no work), and the estimate stays where it is.

Friction estimated here is used only to separate the balance; friction *compensation*
stays with the controller's own law (Paper F's π̂ in ``friction-lc``), whose Lyapunov
argument holds for the model it is given.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from lc_envs.dynamics import RigidBodyModel

__all__ = ["LINK_SPREAD", "SCALE_BOUNDS", "EnergyBalanceEstimator"]

#: bounds of the link scales θ̂ relative to the prior model
SCALE_BOUNDS = (0.5, 2.0)
#: prior standard deviation of a link's own scale, relative to that of the common scale
LINK_SPREAD = 0.2
#: prior standard deviation of the friction parameters [N m s/rad, N m]
_FRICTION_PRIOR = 1.0


class EnergyBalanceEstimator:
    """Link scales θ̂ (and friction π̂) of a prior model from the measured energy balance.

    One call of :meth:`tick` per control tick; its state (the normal equations, the open
    window and the previous tick) is in :meth:`state_dict`.

    Args:
        prior: the controller's prior model (not changed; its link parameters are copied).
        dt: control period [s].
        window: ticks per window of the balance (≥ 2, even on an elastic-joint arm).
        prior_std: prior standard deviation of each link scale (> 0).
        noise_std: standard deviation of one window's balance [J] (> 0).
        friction: a rigid-joint arm, whose joint friction is estimated too and whose drive
            torque is the held command; else an elastic-joint arm, whose drive torque is the
            spring torque measured at every sample.
    """

    #: the arrays of the estimator's state
    state_keys = ("normal", "moment", "estimate", "noise", "windows", "energy0", "work", "viscous", "coulomb", "ticks", "q", "qdot",
                  "tau")

    def __init__(self, prior: RigidBodyModel, dt: float, window: int, prior_std: float, noise_std: float,
                 friction: bool):
        self._model = prior.model.copy()
        self._data = self._model.createData()
        self._phi = np.array([self._model.inertias[j].toDynamicParameters() for j in range(1, self._model.njoints)])
        self.n = self._model.nq
        self.dt = float(dt)
        self.window = int(window)
        self.friction = bool(friction)
        #: a drive torque measured at every sample (the springs), smooth in time: Simpson's rule
        self.smooth = not self.friction
        if self.smooth and self.window % 2:
            raise ValueError(f"window must be an even number of ticks for Simpson's rule, got {window}")
        self._third = self.dt / 3.0
        size = 3 * self.n if friction else self.n
        covariance = np.diag(np.concatenate([np.full(self.n, (LINK_SPREAD * prior_std) ** 2),
                                             np.full(size - self.n, _FRICTION_PRIOR ** 2)]))
        covariance[:self.n, :self.n] += prior_std ** 2  # the common scale of all links
        self._prior_precision = np.linalg.inv(covariance)
        self._prior_mean = np.concatenate([np.ones(self.n), np.zeros(size - self.n)])
        self._noise_floor = float(noise_std) ** 2
        self.reset(np.zeros(self.n), np.zeros(self.n))

    @property
    def link_scale(self) -> np.ndarray:
        """The current θ̂ (one per link, relative to the prior model)."""
        return self.estimate[:self.n].copy()

    def link_energies(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """E_i(q, q̇) [J] of each link in the prior model (kinetic plus gravitational)."""
        model, data = self._model, self._data
        y = (pin.computeKineticEnergyRegressor(model, data, q, qdot)
             + pin.computePotentialEnergyRegressor(model, data, q)).reshape(self.n, 10)
        return (y * self._phi).sum(axis=1)

    def reset(self, q: np.ndarray, qdot: np.ndarray) -> None:
        """Back to the prior, with the first window starting at (q, q̇)."""
        self.normal = self._prior_precision.copy()
        self.moment = self._prior_precision.dot(self._prior_mean)
        self.estimate = self._prior_mean.copy()
        self.noise, self.windows = np.zeros(1), np.zeros(1)
        self._open(q, qdot)
        self.tau = np.full(self.n, np.nan)  # no command yet

    def _open(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray | None = None) -> None:
        self.energy0 = self.link_energies(q, qdot)
        start = self._third * qdot.dot(tau) if self.smooth and tau is not None else 0.0
        self.work, self.ticks = np.full(1, start), np.zeros(1)
        self.viscous, self.coulomb = np.zeros(self.n), np.zeros(self.n)
        self.q, self.qdot = q.copy(), qdot.copy()

    def start_torque(self, tau: np.ndarray) -> None:
        """The link torque [N m] at the start of the tick that follows (the held command, or
        the spring torque measured now)."""
        self.tau = np.array(tau, dtype=float)

    def tick(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray) -> np.ndarray | None:
        """Add the tick that ends at (q, q̇) with the link torque ``tau`` [N m] at its end; at
        the end of a window, the new bounded link scales θ̂ (else None)."""
        if np.isnan(self.tau[0]):  # the first tick of an episode has no command before it
            self._open(q, qdot, tau)
            return None
        if self.smooth:  # composite Simpson over the samples of the window: weights 1 4 2 4 ... 4 1
            self.work += (4.0 if self.ticks[0] % 2 == 0 else 2.0) * self._third * qdot.dot(tau)
        else:  # the held command over the tick, the trapezoid of the measured q̇
            self.work += 0.5 * self.dt * (self.qdot.dot(self.tau) + qdot.dot(tau))
        half = 0.5 * self.dt
        if self.friction:
            self.viscous += half * (self.qdot * self.qdot + qdot * qdot)
            self.coulomb += np.abs(q - self.q)
        self.ticks += 1.0
        self.q, self.qdot = q.copy(), qdot.copy()
        if self.ticks[0] < self.window:
            return None
        if self.smooth:
            self.work -= self._third * qdot.dot(tau)  # the last sample's weight is 1, not 2
        energy = self.link_energies(q, qdot)
        row = energy - self.energy0
        if self.friction:
            row = np.concatenate([row, -self.viscous, -self.coulomb])
        # the balance's noise: the larger of the floor and the mean square of the windows'
        # prediction errors so far, so that noisy measurements weigh less against the prior
        error = float(row.dot(self.estimate)) - float(self.work[0])
        self.windows += 1.0
        self.noise += (error * error - self.noise) / self.windows
        weight = 1.0 / max(self._noise_floor, float(self.noise[0]))
        self.normal = self.normal + weight * np.outer(row, row)
        self.moment = self.moment + (weight * float(self.work[0])) * row
        estimate = np.linalg.solve(self.normal, self.moment)
        estimate[:self.n] = np.clip(estimate[:self.n], *SCALE_BOUNDS)
        estimate[self.n:] = np.minimum(estimate[self.n:], 0.0)
        self.estimate = estimate
        self._open(q, qdot, tau)
        return self.link_scale

    def state_dict(self) -> dict[str, np.ndarray]:
        """A copy of the estimator's state."""
        return {k: np.array(getattr(self, k), dtype=float, copy=True) for k in self.state_keys}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore a state from :meth:`state_dict`."""
        for k in self.state_keys:
            setattr(self, k, np.array(state[k], dtype=float, copy=True))
