"""Adaptation of a controller's model from the energy balance of the measured motion.

A controller whose model masses are wrong regulates its model's energy, not the plant's, and
mis-compensates gravity. This estimator corrects the model online from what a robot's
controller measures: the sensed joint state and its own commands. Nothing of the plant's
energy or parameters enters.

**Parameters.** One scale θ_i per link of the controller's prior model (its mass, first
moment and rotational inertia together: a change of the link's density), so that the link
energy is linear in θ:

    E(q, q̇; θ) = Σ_i θ_i E_i(q, q̇),      E_i = T_i + U_g,i  (link i's kinetic and
                                                           gravitational energy, prior model),

with E_i from Pinocchio's kinetic- and potential-energy regressors contracted with the prior
model's dynamic parameters. On the rigid-joint arms the plant's joint friction joins as
nuisance parameters π = (π_v, π_c) ≤ 0 (τ_f = π_v ∘ q̇ + π_c ∘ sgn q̇, Paper F's convention).

**Energy balance** (no accelerations needed). For a weight w(t) that rises linearly from 0
to 1 over a boundary block A, stays 1, and falls to 0 over a block B,

    Σ_i θ_i (Ē_i,B − Ē_i,A) − π_vᵀ ∫ w q̇∘q̇ dt − π_cᵀ ∫ w |q̇| dt = ∫ w q̇ᵀ τ_link dt,

with Ē the mean over a block (integrate ẇ E by parts). Averaging the energy over a block of
``adaptation_blend`` instead of reading it at one sample divides the measurement noise of
the window's ends by about √(samples): that noise enters the regressors, and least squares
with noisy regressors is biased. Consecutive windows share their blocks (the weights add up
to 1), one every ``adaptation_window``. τ_link is the torque the drive applies to the links:

- rigid-joint arm: the held command u (clipped as the plant clips it), over a tick by the
  trapezoid of the measured q̇ (uᵀ Δq would be exact, but under measurement noise the
  command of a feedback law is correlated with the noise of q at the tick, a bias of order
  gain · σ² per tick); ∫ w |q̇| dt by Σ w |Δq| (exact while q̇ keeps its sign over a tick);
- elastic-joint arm: the spring torque K(θ_m − q) of the measured motor and link angles
  (Paper E (3a); springs and motor inertias are known), a smooth power integrated by
  Simpson's rule per block (the trapezoid's error, ∝ Δt² times the spring power's curvature,
  is the largest term of the balance on a nominal model otherwise: docs/design-choices.md).
  The energies' block means are Simpson's too.

**Estimate.** Each window adds a row r [θ; π] = b. The estimate is the posterior mean under a
Gaussian prior, from the accumulated sums Σ rrᵀ, Σ rb, Σ b²:

    [θ̂; π̂] = argmin Σ_k (r_k [θ; π] − b_k)² / σ_b² + (θ − 1)ᵀ Σ_θ⁻¹ (θ − 1) + ‖π‖² / σ_π².

The prior is the controller's model: θ = s 1 + δ, a common scale s of standard deviation
σ = ``adaptation_prior`` and independent link deviations δ_i of the same deviation
(Σ_θ = σ² (11ᵀ + I)), and no friction (σ_π = 1 N m s/rad, N m). σ_b² is the mean square
residual of all windows at the last estimate, never below ``adaptation_noise``²: measured
from the data, so that noisy measurements weigh less against the prior.

**What moves the model: the directions the cycle determines.** A limit cycle is a 1-D
motion: the rows span only the combinations of link energies that vary along it (on
FrictionArm the free joint and the joints coupled to it; a link that does not move relative
to gravity along the orbit is not seen), and under noise some of those only poorly. The
model takes θ̂ only along the eigen-directions of θ's posterior covariance whose standard
deviation is below ``adaptation_threshold``; along the others it keeps the prior. What
error matters differs by arm: on ElasticArm the regulated energy holds the gravitational
potential, so a small link-scale error costs more energy and constraint error than
measurement noise does (threshold 0.002: under ``obs-noise`` nothing qualifies within an
episode); on FrictionArm Paper F's potential holds no mass, and the threshold 0.03 lets the
model move within the first seconds, before friction can stop an arm that the wrong model
drives (docs/design-choices.md has the sizes, docs/designs.md both runs). The applied
scales are bounded to :data:`SCALE_BOUNDS`, π̂ ≤ 0. At rest the balance says nothing (no
motion, no work), and the estimate stays where it is.

**What the class cannot represent** (measured in docs/designs.md). A density scale per link
holds a uniform mass error, or one per link, exactly; it does not hold a payload off a link's
centre of mass (its mass, first moment and inertia change out of proportion) nor a centre of
mass that moved. Under a 0.5 kg tool beyond FrictionArm's hand the estimate runs into
:data:`SCALE_BOUNDS` (hand × 2, forearm × 0.5) or moves the model where friction then stops the
arm, up to 1.8× the energy error of the unadapted law; nothing here tests whether the class
explains the balance. On an elastic-joint arm the drive torque is the spring torque computed
with the controller's K: the balance identifies the links' parameters in units of the spring
stiffness (θ φ / K), so a stiffness error is indistinguishable from a common scale of the
links (springs 10 % soft: θ̂ = 1/0.9 on every link), which makes the gravity compensation
consistent and the regulated energy the plant's × K_true/K_model. Motor inertia is not in the
balance at all.

Friction estimated here only separates the balance; friction *compensation* stays with the
controller's own law (Paper F's π̂ in ``friction-lc``), whose Lyapunov argument holds for the
model it is given.
"""

from __future__ import annotations

import copy

import numpy as np
import pinocchio as pin

from lc_envs.dynamics import RigidBodyModel

__all__ = ["LINK_SPREAD", "SCALE_BOUNDS", "EnergyBalanceEstimator"]

#: bounds of the link scales θ̂ relative to the prior model
SCALE_BOUNDS = (0.5, 2.0)
#: prior standard deviation of a link's own scale, relative to that of the common scale
LINK_SPREAD = 1.0
#: prior standard deviation of the friction parameters [N m s/rad, N m]
_FRICTION_PRIOR = 1.0


class EnergyBalanceEstimator:
    """Link scales θ̂ (and friction π̂) of a prior model from the measured energy balance.

    One call of :meth:`tick` per control tick; its state (the accumulated sums, the two
    windows open across a boundary and the previous tick) is in :meth:`state_dict`.

    Args:
        prior: the controller's prior model (not changed; its link parameters are copied).
        dt: control period [s].
        window: ticks from one window's start to the next (even, > blend).
        blend: ticks of a boundary block (even, ≥ 2), over which one window's weight falls
            and the next one's rises.
        prior_std: prior standard deviation of the common scale of the links (> 0).
        noise_std: floor of the standard deviation of one window's balance [J] (> 0).
        threshold: posterior standard deviation below which a combination of link scales
            moves the model (> 0).
        friction: a rigid-joint arm, whose joint friction is estimated too and whose drive
            torque is the held command; else an elastic-joint arm, whose drive torque is the
            spring torque measured at every sample.
    """

    #: the arrays of the estimator's state
    state_keys = ("gram", "moment", "work_sq", "estimate", "applied", "windows", "phase", "started", "work", "viscous",
                  "coulomb", "energy_start", "block_energy", "q", "qdot", "tau")

    def __init__(self, prior: RigidBodyModel, dt: float, window: int, blend: int, prior_std: float,
                 noise_std: float, threshold: float, friction: bool):
        if window % 2 or blend % 2 or blend < 2 or window <= blend:
            raise ValueError(f"window and blend must be even numbers of ticks with window > blend >= 2, "
                             f"got {window} and {blend}")
        # the prior model, kept apart from the controller's (which the estimate rescales)
        self._prior = copy.deepcopy(prior)
        model = self._prior.model
        self._phi = np.array([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])
        self.n = model.nq
        self.dt = float(dt)
        self.window, self.blend = int(window), int(blend)
        self.friction = bool(friction)
        #: a drive torque measured at every sample (the springs), smooth in time: Simpson's rule
        self.smooth = not self.friction
        size = 3 * self.n if friction else self.n
        covariance = np.diag(np.concatenate([np.full(self.n, (LINK_SPREAD * prior_std) ** 2),
                                             np.full(size - self.n, _FRICTION_PRIOR ** 2)]))
        covariance[:self.n, :self.n] += prior_std ** 2  # the common scale of all links
        self._prior_precision = np.linalg.inv(covariance)
        self._prior_mean = np.concatenate([np.ones(self.n), np.zeros(size - self.n)])
        self._noise_floor = float(noise_std) ** 2
        self._threshold = float(threshold)
        self.reset()

    @property
    def link_scale(self) -> np.ndarray:
        """The link scales applied to the model: θ̂ in its determined directions, the prior in
        the others (one per link, relative to the prior model)."""
        return self.applied.copy()

    def link_energies(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """E_i(q, q̇) [J] of each link in the prior model (kinetic plus gravitational)."""
        model, data = self._prior.model, self._prior.data
        y = (pin.computeKineticEnergyRegressor(model, data, q, qdot)
             + pin.computePotentialEnergyRegressor(model, data, q)).reshape(self.n, 10)
        return (y * self._phi).sum(axis=1)

    def reset(self) -> None:
        """Back to the prior; the first window starts at the next tick."""
        size = len(self._prior_mean)
        self.gram, self.moment, self.work_sq = np.zeros((size, size)), np.zeros(size), np.zeros(1)
        self.estimate = self._prior_mean.copy()
        self.applied = np.ones(self.n)
        self.windows = np.zeros(1)
        # slot 0: the window whose weight falls in the current boundary block, slot 1: the one
        # whose weight rises (and stays 1 after the block)
        self.work, self.viscous, self.coulomb = np.zeros(2), np.zeros((2, self.n)), np.zeros((2, self.n))
        self.energy_start, self.block_energy = np.zeros((2, self.n)), np.zeros(self.n)
        self.phase, self.started = np.zeros(1), np.zeros(2)
        self.q, self.qdot = np.zeros(self.n), np.zeros(self.n)
        self.tau = np.full(self.n, np.nan)  # no tick yet

    def start_torque(self, tau: np.ndarray) -> None:
        """The link torque [N m] at the start of the tick that follows (the held command, or
        the spring torque measured now)."""
        self.tau = np.array(tau, dtype=float)

    def _weights(self, phase: int) -> np.ndarray:
        """(falling window, rising window) weights at a sample of the cycle's phase."""
        if phase >= self.blend:
            return np.array([0.0, 1.0])
        r = phase / self.blend
        return np.array([1.0 - r, r])

    def tick(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray) -> np.ndarray | None:
        """Add the tick that ends at (q, q̇) with the link torque ``tau`` [N m] at its end; when
        a window closes, the new bounded link scales θ̂ (else None)."""
        if np.isnan(self.tau[0]):  # the first sample of an episode: a window starts with weight 0
            self.phase[0] = 0.0
            self._sample(q, qdot, tau, 0)
            self.q, self.qdot = q.copy(), qdot.copy()
            return None
        previous = int(self.phase[0])
        phase = previous + 1
        w0, w1 = self._weights(previous), self._weights(phase)
        if not self.smooth:  # the held command over the tick, the trapezoid of the measured q̇
            half = 0.5 * self.dt
            p0, p1 = self.qdot.dot(self.tau), qdot.dot(tau)
            self.work += half * (w0 * p0 + w1 * p1)
            v0, v1 = self.qdot * self.qdot, qdot * qdot
            self.viscous += half * (np.outer(w0, v0) + np.outer(w1, v1))
            self.coulomb += np.outer(0.5 * (w0 + w1), np.abs(q - self.q))
        self.q, self.qdot = q.copy(), qdot.copy()
        if phase == self.window:  # the next cycle: the rising window starts to fall
            self.work[0], self.viscous[0], self.coulomb[0] = self.work[1], self.viscous[1], self.coulomb[1]
            self.energy_start[0], self.started[0] = self.energy_start[1], self.started[1]
            self.work[1], self.viscous[1], self.coulomb[1], self.started[1] = 0.0, 0.0, 0.0, 0.0
            phase = 0
        self.phase[0] = float(phase)
        return self._sample(q, qdot, tau, phase)

    def _sample(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray, phase: int) -> np.ndarray | None:
        """The sample at ``phase``: Simpson terms of the smooth power and of the block's mean
        energy; at the end of a block, the falling window closes and the rising one starts."""
        third = self.dt / 3.0
        in_block = phase <= self.blend
        if self.smooth:
            # composite Simpson per block (the weight is linear in each): 4 at odd samples of a
            # block, 2 at even ones and at block edges (1 + 1 where two blocks meet; at the ends
            # of a window's support its weight is 0)
            c = 4.0 if phase % 2 else 2.0
            self.work += (third * c * qdot.dot(tau)) * self._weights(phase)
        if not in_block:
            return None
        edge = phase in (0, self.blend)
        self.block_energy += (1.0 if edge else (4.0 if phase % 2 else 2.0)) / (3.0 * self.blend) * \
            self.link_energies(q, qdot)
        if phase < self.blend:
            return None
        mean = self.block_energy.copy()  # the block's mean energy: the end of one window, the start of the next
        self.block_energy[:] = 0.0
        closing = bool(self.started[0])
        self.energy_start[1], self.started[1] = mean, 1.0
        if not closing:
            return None
        self.started[0] = 0.0
        return self._close(mean - self.energy_start[0], float(self.work[0]), self.viscous[0], self.coulomb[0])

    def _close(self, delta: np.ndarray, work: float, viscous: np.ndarray, coulomb: np.ndarray) -> np.ndarray:
        """Add one window's balance to the estimate; the new link scales applied to the model."""
        row = np.concatenate([delta, -viscous, -coulomb]) if self.friction else delta
        self.gram += np.outer(row, row)
        self.moment += work * row
        self.windows += 1.0
        self.work_sq += work * work
        # the balance's noise: the mean square residual of every window at the last estimate
        # (never below the floor), so that noisy measurements weigh less against the prior
        theta = self.estimate
        residual = float(self.work_sq[0] - 2.0 * theta.dot(self.moment) + theta.dot(self.gram.dot(theta)))
        weight = 1.0 / max(self._noise_floor, residual / float(self.windows[0]))
        covariance = np.linalg.inv(self._prior_precision + weight * self.gram)
        estimate = covariance.dot(self._prior_precision.dot(self._prior_mean) + weight * self.moment)
        estimate[self.n:] = np.minimum(estimate[self.n:], 0.0)
        self.estimate = estimate
        # only the combinations of link scales the windows have determined move the model: the
        # eigen-directions of θ's posterior covariance whose standard deviation is below the
        # threshold; the others stay at the prior
        values, vectors = np.linalg.eigh(covariance[:self.n, :self.n])
        known = vectors[:, values < self._threshold ** 2]
        self.applied = np.clip(1.0 + known.dot(known.T.dot(estimate[:self.n] - 1.0)), *SCALE_BOUNDS)
        return self.link_scale

    def state_dict(self) -> dict[str, np.ndarray]:
        """A copy of the estimator's state."""
        return {k: np.array(getattr(self, k), dtype=float, copy=True) for k in self.state_keys}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore a state from :meth:`state_dict`."""
        for k in self.state_keys:
            setattr(self, k, np.array(state[k], dtype=float, copy=True))
