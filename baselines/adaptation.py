"""Adaptation of a controller's model from the energy balance of the measured motion.

A controller whose model masses are wrong regulates its model's energy, not the plant's, and
mis-compensates gravity. This estimator corrects the model online from what a robot's
controller measures: the sensed joint state and its own commands. Nothing of the plant's
energy or parameters enters.

**Parameters.** One scale θ_i per link of the controller's prior model (its mass, first
moment and rotational inertia together: a change of the link's density) and, with
``payload_std`` > 0, a payload ψ on the last link: the ten dynamic parameters (Pinocchio's
order: m, m c, the inertia at the link frame's origin) added to that link's, which hold any
rigid body fixed to it (a tool, a centre of mass moved). The energy is linear in both:

    E(q, q̇; θ, ψ) = Σ_i θ_i E_i(q, q̇) + Y_n(q, q̇) ψ,     E_i = T_i + U_g,i  (link i's kinetic and
                                                        gravitational energy, prior model),

with Y_n the last link's row of Pinocchio's kinetic- and potential-energy regressors and E_i
those regressors contracted with the prior model's dynamic parameters. On the rigid-joint
arms the plant's joint friction joins as nuisance parameters π = (π_v, π_c)
(τ_f = π_v ∘ q̇ + π_c ∘ sgn q̇, Paper F's convention).

**Energy balance** (no accelerations needed). For a weight w(t) that rises linearly from 0
to 1 over a boundary block A, stays 1, and falls to 0 over a block B,

    Σ_i θ_i (Ē_i,B − Ē_i,A) + (Ȳ_n,B − Ȳ_n,A) ψ − π_vᵀ ∫ w q̇∘q̇ dt − π_cᵀ ∫ w |q̇| dt = ∫ w q̇ᵀ τ_link dt,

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

**Estimate.** Each window adds a row r [θ; ψ; π] = b. The estimate is the posterior mean under a
Gaussian prior, from the accumulated sums Σ rrᵀ, Σ rb, Σ b²:

    [θ̂; ψ̂; π̂] = argmin Σ_k (r_k [θ; ψ; π] − b_k)² / σ_b² + (θ − 1)ᵀ Σ_θ⁻¹ (θ − 1) + ψᵀ Σ_ψ⁻¹ ψ + ‖π‖² / σ_π².

The prior is the controller's model: θ = s 1 + δ, a common scale s of standard deviation
σ = ``adaptation_prior`` and independent link deviations δ_i of the same deviation
(Σ_θ = σ² (11ᵀ + I)); no payload, with a mass of deviation σ_m = ``payload_std`` × the last
link's mass, first moments σ_m ℓ and inertias σ_m ℓ² (ℓ = ``payload_reach``; Σ_ψ diagonal);
no friction (σ_π = 1 N m s/rad, N m), which is not constrained in sign: it only separates
the balance, and along a cycle its columns are nearly collinear (every joint's q̇² ∝ the
same speed), so its values are combinations, not the joints' friction. σ_b² is the mean square
residual of all windows at the last estimate, never below ``adaptation_noise``²: measured
from the data, so that noisy measurements weigh less against the prior.

**What moves the model: the directions the cycle determines.** A limit cycle is a 1-D
motion: the rows span only the combinations of link energies that vary along it (on
FrictionArm the free joint and the joints coupled to it; a link that does not move relative
to gravity along the orbit is not seen; on a planar arm a payload's inertia about the axes
the arm does not turn about), and under noise some of those only poorly. The candidate
model takes the estimate only along the eigen-directions of the model parameters' posterior
covariance (ψ in units of its prior deviation relative to σ, so that one threshold serves
both) whose standard deviation is below ``adaptation_threshold``; along the others it keeps
the prior. What
error matters differs by arm: on ElasticArm the regulated energy holds the gravitational
potential, so a small link-scale error costs more energy and constraint error than
measurement noise does (threshold 0.002: under ``obs-noise`` nothing qualifies within an
episode); on FrictionArm Paper F's potential holds no mass, and the threshold 0.03 lets the
model move within the first seconds, before friction can stop an arm that the wrong model
drives (docs/design-choices.md has the sizes, docs/designs.md both runs). The candidate's
scales are bounded to :data:`SCALE_BOUNDS`; its payload is halved until the last link is a
rigid body (:func:`physically_consistent`) of a mass within SCALE_BOUNDS of the prior's. At
rest the balance says nothing (no motion, no work), and the estimate stays where it is.

**The test of fit: the model moves only while it explains the balance better.** Before a
window enters the estimate, each model on offer predicts its work, each with the friction the
earlier windows give it; the squared errors add up in ``score``. The models are nested: the
candidate of the whole class, with a payload in it the candidate of link scales alone (the
same windows, the payload held at zero, its own determined directions), and the prior. The
controller takes the one whose sum is the least (ties to the larger class): a prequential
comparison, each window predicted by a model fitted without it, so that a class that does
not explain the measured balance (or an estimate fitted to noise) loses to a smaller one and
never drives the arm. The nesting matters where a larger class is not needed: under a common
mass error of the Panda's model (+20 %) the payload's ten parameters take part of the last
links' error and leave the others at the prior (0.070 J against 0.112 unadapted, start 20000),
where link scales alone predict the windows 17× better and reach 0.00045 J. A candidate
clipped to the bounds stays on offer: replacing it with the prior helped where the whole
class held what the windows asked for and hurt where the clipped model served the law
(measured both ways in docs/designs.md, "The set point and the bounds"). It tests the
balance, not the control: a model that predicts the energy better can still regulate worse
where the balance does not see what the law needs (below).

**The misfit: whether the model on offer explains the balance as well as the class does.**
:attr:`EnergyBalanceEstimator.misfit` is the candidate's squared prediction error of each window
relative to σ_b² (the mean square residual of the class's posterior mean over the windows
before, never below the floor: below), averaged over the last :data:`MISFIT_SECONDS`. σ_b²
holds the noise and whatever the class misses alike, so a class that misses every window the
same way raises it too and the misfit stays near one (ElasticArm's link friction: 1.0–1.2;
its nominal plant, where the floor dominates, 0.01–0.18). What it flags is a candidate that
predicts the windows far worse than the class's own fit explains them: one held at
:data:`SCALE_BOUNDS` or at the prior along directions the windows have not determined, or an
estimate still settling. Measured on FrictionArm (friction-lc+adaptation, starts 20000–20004,
1 s means over 3–9 s): at most 17 under the model errors of its class, the forearm's centre of
mass 3 cm off, delay, noise, twice the friction and low energy (425 over one second on a start
that friction has stopped); 37–4.7e5 under the 0.5 kg tool beyond the hand from 5 s on
(10–24 at 4 s on three starts), where the candidate sits at its bounds (hand × 2, forearm ×
0.5); 0.7–10.6 with that tool behind the delay and noise, whose σ_b² the noise makes 1e6 times
the floor: there it cannot tell. On ElasticArm (elastic-lc+adaptation, starts 20000–20002, 3–9 s)
it stays at 0.001–2.3 under the nominal plant, delay, noise, the 1.5 kg tool (which the class
holds), the last link's centre of mass 3 cm off and link friction, and 0.4–26 with the tool
behind delay and noise; under softer springs 40–6400 on one start of three. It is a statistic
of what the controller measures (its own model's balance), for a supervisor to read
(:mod:`baselines.supervision`); it moves nothing here. At rest it keeps its last value.

**What the class cannot represent, and what the balance cannot see** (measured in
docs/designs.md). Link scales hold a uniform mass error, or one per link, exactly; the
payload holds any rigid change of the last link (ElasticArm's 1.5 kg at the tip: its mass and
first moment within 0.1 %, the energy error about 12,000× below the unadapted law's), not one of an
inner link. On FrictionArm the estimate does not find a tool beyond the hand: on the cycle the
energy is constant and the balance measures little but friction, and the fast threshold lets
it move the hand's scale instead; there the payload is off by default
(lc_envs/plants.py). With link scales alone under that tool the candidate runs into
:data:`SCALE_BOUNDS` (hand × 2, forearm × 0.5) and, on starts where it still predicts the
balance better than the prior, moves the model where friction stops the arm (up to 1.9× the
unadapted law's energy error). On an elastic-joint arm the drive torque is the spring torque computed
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
import math

import numpy as np
import pinocchio as pin

from lc_envs.dynamics import RigidBodyModel

__all__ = ["LINK_SPREAD", "MISFIT_SECONDS", "SCALE_BOUNDS", "EnergyBalanceEstimator", "physically_consistent"]

#: bounds of the link scales θ̂ relative to the prior model (and of the last link's mass with
#: its payload, relative to the prior's)
SCALE_BOUNDS = (0.5, 2.0)
#: prior standard deviation of a link's own scale, relative to that of the common scale
LINK_SPREAD = 1.0
#: prior standard deviation of the friction parameters [N m s/rad, N m]
_FRICTION_PRIOR = 1.0
#: bound of a window's sums [J, rad² s⁻¹, rad] (far beyond any motion of an arm): their squares enter
#: the Gram matrix, which they must not overflow
_SUM_LIMIT = 1e100
#: halvings of a payload estimate that the bounds reject before it is dropped
_SHRINK_STEPS = 20
#: the span [s] of windows the misfit averages: long enough that one window's noise (a χ²
#: variable with one degree of freedom) does not carry it, short against the 2 s the estimate
#: takes to settle from a random start
MISFIT_SECONDS = 1.0


def physically_consistent(phi: np.ndarray) -> bool:
    """Whether Pinocchio's ten dynamic parameters (m, m c, inertia at the frame's origin) are
    those of a rigid body: the pseudo-inertia [[tr(I)/2 1 − I, m c], [m cᵀ, m]] is positive
    definite (Wensing, Kim and Slotine 2017), i.e. a positive mass distribution has them."""
    m, h = phi[0], phi[1:4]
    inertia = np.array([[phi[4], phi[5], phi[7]], [phi[5], phi[6], phi[8]], [phi[7], phi[8], phi[9]]])
    pseudo = np.empty((4, 4))
    pseudo[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    pseudo[:3, 3] = pseudo[3, :3] = h
    pseudo[3, 3] = m
    return bool(np.linalg.eigvalsh(pseudo)[0] > 0.0)


class EnergyBalanceEstimator:
    """Link scales θ̂, a payload ψ̂ on the last link (and friction π̂) of a prior model from the
    measured energy balance, with the test of fit that chooses between them and the prior.

    One call of :meth:`tick` per control tick; its state (the accumulated sums, the two
    windows open across a boundary, the previous tick and the fit scores) is in
    :meth:`state_dict`.

    Args:
        prior: the controller's prior model (not changed; its link parameters are copied).
        dt: control period [s].
        window: ticks from one window's start to the next (even, > blend).
        blend: ticks of a boundary block (even, ≥ 2), over which one window's weight falls
            and the next one's rises.
        prior_std: prior standard deviation of the common scale of the links (> 0).
        noise_std: floor of the standard deviation of one window's balance [J] (> 0).
        threshold: posterior standard deviation below which a combination of the parameters
            moves the model (> 0; in units of ``prior_std``, module docstring).
        friction: a rigid-joint arm, whose joint friction is estimated too and whose drive
            torque is the held command; else an elastic-joint arm, whose drive torque is the
            spring torque measured at every sample.
        payload_std: prior standard deviation of a payload's mass on the last link, relative
            to that link's mass (≥ 0; 0: no payload in the class).
        payload_reach: length [m] that scales the payload's prior: first moment σ_m ℓ,
            inertia σ_m ℓ² (> 0).
    """

    #: the arrays of the estimator's state
    state_keys = ("gram", "moment", "work_sq", "estimate", "candidate", "candidate_links", "applied", "score",
                  "fit", "windows", "phase", "started", "work", "viscous", "coulomb", "energy_start", "block_energy", "q",
                  "qdot", "tau")

    def __init__(self, prior: RigidBodyModel, dt: float, window: int, blend: int, prior_std: float,
                 noise_std: float, threshold: float, friction: bool, payload_std: float = 0.0,
                 payload_reach: float = 0.15):
        if window % 2 or blend % 2 or blend < 2 or window <= blend:
            raise ValueError(f"window and blend must be even numbers of ticks with window > blend >= 2, "
                             f"got {window} and {blend}")
        # the prior model, kept apart from the controller's (which the estimate changes)
        self._prior = copy.deepcopy(prior)
        model = self._prior.model
        self._phi = np.array([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])
        self.n = n = model.nq
        self.dt = float(dt)
        self.window, self.blend = int(window), int(blend)
        self.friction = bool(friction)
        #: a drive torque measured at every sample (the springs), smooth in time: Simpson's rule
        self.smooth = not self.friction
        self.payload = payload_std > 0.0
        #: the model's parameters: n link scales, then the payload's ten dynamic parameters
        self.k = n + (10 if self.payload else 0)
        sigma = np.full(self.k, float(prior_std))  # the model parameters' prior deviations
        if self.payload:
            mass = payload_std * self._phi[-1, 0]
            sigma[n:] = mass * np.array([1.0] + [payload_reach] * 3 + [payload_reach ** 2] * 6)
        #: the model parameters in units of the link scales' prior deviation: the threshold's
        self._unit = sigma / prior_std
        size = self.k + (2 * n if friction else 0)
        covariance = np.diag(np.concatenate([(LINK_SPREAD * prior_std) ** 2 * np.ones(n), sigma[n:] ** 2,
                                             np.full(size - self.k, _FRICTION_PRIOR ** 2)]))
        covariance[:n, :n] += prior_std ** 2  # the common scale of all links
        self._prior_precision = np.linalg.inv(covariance)
        self._prior_mean = np.concatenate([np.ones(n), np.zeros(size - n)])
        #: the parameters of the link scales' class (the payload held at zero): the prior's
        #: precision is block diagonal in links, payload and friction, so its block is that
        #: class's prior
        self._links = np.concatenate([np.arange(n), np.arange(self.k, size)])
        self._noise_floor = float(noise_std) ** 2
        self._threshold = float(threshold)
        #: the windows the misfit averages
        self._fit_windows = max(1, round(MISFIT_SECONDS / (self.window * self.dt)))
        self.reset()

    @property
    def link_scale(self) -> np.ndarray:
        """The link scales applied to the model: θ̂ in its determined directions, the prior in
        the others (one per link, relative to the prior model)."""
        return self.applied[:self.n].copy()

    @property
    def misfit(self) -> float:
        """The candidate's mean squared prediction error over the last :data:`MISFIT_SECONDS` of
        windows, relative to the balance's noise σ_b² before each (module docstring); 0 before
        the first window closes."""
        seen = min(int(self.windows[0]), self.fit.size)
        return float(self.fit[:seen].mean()) if seen else 0.0

    @property
    def payload_parameters(self) -> np.ndarray:
        """The payload ψ̂ applied to the last link: Pinocchio's ten dynamic parameters in its
        frame (kg, kg m, kg m²); zeros without a payload in the class."""
        return self.applied[self.n:].copy() if self.payload else np.zeros(10)

    def link_parameters(self) -> np.ndarray:
        """The links' dynamic parameters the model takes (n × 10, Pinocchio's order): the prior's
        scaled by θ̂, the payload added to the last."""
        phi = self._phi * self.applied[:self.n, None]
        phi[-1] += self.payload_parameters
        return phi

    def features(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """The energy's regressors in the model parameters at (q, q̇): each link's energy E_i in
        the prior model [J] (kinetic plus gravitational), then the last link's ten
        energy regressors (the payload's)."""
        model, data = self._prior.model, self._prior.data
        y = (pin.computeKineticEnergyRegressor(model, data, q, qdot)
             + pin.computePotentialEnergyRegressor(model, data, q)).reshape(self.n, 10)
        energies = (y * self._phi).sum(axis=1)
        return np.concatenate([energies, y[-1]]) if self.payload else energies

    def reset(self) -> None:
        """Back to the prior; the first window starts at the next tick."""
        size = len(self._prior_mean)
        self.gram, self.moment, self.work_sq = np.zeros((size, size)), np.zeros(size), np.zeros(1)
        self.estimate = self._prior_mean.copy()
        self.candidate, self.applied = self._prior_mean[:self.k].copy(), self._prior_mean[:self.k].copy()
        self.candidate_links = self._prior_mean[:self.k].copy()  # the link scales' class (== candidate without payload)
        # squared prediction errors of the models on offer: the candidate, the link scales' candidate
        # (with a payload in the class), the prior
        self.score = np.zeros(3 if self.payload else 2)
        #: the candidate's squared prediction errors relative to σ_b² of the last windows (a ring,
        #: window k at k mod its length)
        self.fit = np.zeros(self._fit_windows)
        self.windows = np.zeros(1)
        # slot 0: the window whose weight falls in the current boundary block, slot 1: the one
        # whose weight rises (and stays 1 after the block)
        self.work, self.viscous, self.coulomb = np.zeros(2), np.zeros((2, self.n)), np.zeros((2, self.n))
        self.energy_start, self.block_energy = np.zeros((2, self.k)), np.zeros(self.k)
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
        a window closes, the links' dynamic parameters the model takes (else None).

        Raises:
            ValueError: if the tick's sums overflow or exceed 1e100 (a state far beyond any
                motion of the arm); the estimator is then exactly as before the call.
        """
        saved = {key: getattr(self, key) for key in self.state_keys}
        try:
            phi = self._tick(q, qdot, tau)
            # sums whose squares could overflow a later window's would poison every tick after it
            size = max(np.abs(self.work).max(), np.abs(self.viscous).max(), np.abs(self.coulomb).max(),
                       np.abs(self.block_energy).max())
            if not (size < _SUM_LIMIT and np.isfinite(self.gram).all() and np.isfinite(self.applied).all()):
                raise FloatingPointError
        except (FloatingPointError, np.linalg.LinAlgError):
            for key, value in saved.items():
                setattr(self, key, value)
            raise ValueError(f"the energy balance overflows at q = {q.tolist()} rad, q̇ = {qdot.tolist()} rad/s "
                             f"(the estimator is left as it was)") from None
        return phi

    def _tick(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray) -> np.ndarray | None:
        # the state's arrays are replaced, never written into: tick() undoes a failed tick by
        # restoring the references it kept
        if np.isnan(self.tau[0]):  # the first sample of an episode: a window starts with weight 0
            self.phase = np.zeros(1)
            self._sample(q, qdot, tau, 0)
            self.q, self.qdot = q.copy(), qdot.copy()
            return None
        previous = int(self.phase[0])
        phase = previous + 1
        w0, w1 = self._weights(previous), self._weights(phase)
        if not self.smooth:  # the held command over the tick, the trapezoid of the measured q̇
            half = 0.5 * self.dt
            p0, p1 = self.qdot.dot(self.tau), qdot.dot(tau)
            self.work = self.work + half * (w0 * p0 + w1 * p1)
            v0, v1 = self.qdot * self.qdot, qdot * qdot
            self.viscous = self.viscous + half * (np.outer(w0, v0) + np.outer(w1, v1))
            self.coulomb = self.coulomb + np.outer(0.5 * (w0 + w1), np.abs(q - self.q))
        self.q, self.qdot = q.copy(), qdot.copy()
        if phase == self.window:  # the next cycle: the rising window starts to fall
            self.work = np.array([self.work[1], 0.0])
            self.viscous, self.coulomb = (np.stack([a[1], np.zeros(self.n)]) for a in (self.viscous, self.coulomb))
            self.energy_start = np.stack([self.energy_start[1], self.energy_start[1]])
            self.started = np.array([self.started[1], 0.0])
            phase = 0
        self.phase = np.array([float(phase)])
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
            self.work = self.work + (third * c * qdot.dot(tau)) * self._weights(phase)
        if not in_block:
            return None
        edge = phase in (0, self.blend)
        self.block_energy = self.block_energy + (1.0 if edge else (4.0 if phase % 2 else 2.0)) / (3.0 * self.blend) \
            * self.features(q, qdot)
        if phase < self.blend:
            return None
        mean = self.block_energy  # the block's mean energy: the end of one window, the start of the next
        self.block_energy = np.zeros(self.k)
        closing = bool(self.started[0])
        self.energy_start = np.stack([self.energy_start[0], mean])
        self.started = np.array([0.0, 1.0])
        if not closing:
            return None
        return self._close(mean - self.energy_start[0], float(self.work[0]), self.viscous[0], self.coulomb[0])

    def _close(self, delta: np.ndarray, work: float, viscous: np.ndarray, coulomb: np.ndarray) -> np.ndarray:
        """Add one window's balance to the estimate; the link parameters the model takes next."""
        row = np.concatenate([delta, -viscous, -coulomb]) if self.friction else delta
        k, prior = self.k, self._prior_mean
        # the test of fit, before the window enters the estimate: how well each model on offer
        # (each with the friction the windows so far give it) predicts this window's work
        offers = self._offers()
        errors = np.square([row[:k].dot(x) + row[k:].dot(self._friction_given(x)) - work for x in offers])
        self.score = self.score + errors
        fit = self.fit.copy()
        fit[int(self.windows[0]) % fit.size] = errors[0] * self._weight()
        self.fit = fit
        self.gram = self.gram + np.outer(row, row)
        self.moment = self.moment + work * row
        self.windows = self.windows + 1.0
        self.work_sq = self.work_sq + work * work
        if not (np.isfinite(self.gram).all() and math.isfinite(float(self.work_sq[0]))):
            raise FloatingPointError
        weight = self._weight()
        covariance = np.linalg.inv(self._prior_precision + weight * self.gram)
        estimate = covariance.dot(self._prior_precision.dot(prior) + weight * self.moment)
        self.estimate = estimate
        self.candidate = self._bounded(self._determined(estimate[:k], covariance[:k, :k], self._unit))
        if self.payload:  # the same windows in the link scales' class
            links, n = self._links, self.n
            block = np.ix_(links, links)
            cov = np.linalg.inv(self._prior_precision[block] + weight * self.gram[block])
            est = cov.dot(self._prior_precision[block].dot(prior[links]) + weight * self.moment[links])
            scales = np.clip(self._determined(est[:n], cov[:n, :n], self._unit[:n]), *SCALE_BOUNDS)
            self.candidate_links = np.concatenate([scales, np.zeros(k - n)])
        else:
            self.candidate_links = self.candidate.copy()
        # the model the controller takes: the one that has predicted the windows best (ties to the
        # larger class; a class that does not explain the balance, or an estimate not yet settled,
        # never drives the arm)
        self.applied = self._offers()[int(np.argmin(self.score))].copy()
        return self.link_parameters()

    def _offers(self) -> list[np.ndarray]:
        """The models on offer, in the order of ``score``: the candidate, the link scales'
        candidate (with a payload in the class), the prior."""
        prior = self._prior_mean[:self.k]
        return [self.candidate, self.candidate_links, prior] if self.payload else [self.candidate, prior]

    def _determined(self, estimate: np.ndarray, covariance: np.ndarray, unit: np.ndarray) -> np.ndarray:
        """The prior moved by the estimate only along the combinations the windows have
        determined: the eigen-directions of the model parameters' posterior covariance (in
        units of the link scales' prior deviation) whose standard deviation is below the
        threshold; along the others it stays."""
        prior = self._prior_mean[:len(estimate)]
        values, vectors = np.linalg.eigh(covariance / np.outer(unit, unit))
        known = vectors[:, values < self._threshold ** 2]
        return prior + unit * known.dot(known.T.dot((estimate - prior) / unit))

    def _weight(self) -> float:
        """1/σ_b²: the inverse of the balance's noise, the mean square residual of every window at
        the last estimate (never below the floor), so that noisy windows weigh less against
        the prior."""
        theta = self.estimate
        residual = float(self.work_sq[0] - 2.0 * theta.dot(self.moment) + theta.dot(self.gram.dot(theta)))
        return 1.0 / max(self._noise_floor, residual / max(float(self.windows[0]), 1.0))

    def _friction_given(self, x: np.ndarray) -> np.ndarray:
        """The friction estimate of the windows so far with the model's parameters held at ``x``
        (empty on an elastic-joint arm)."""
        k = self.k
        if not self.friction or not self.windows[0]:
            return np.zeros(len(self._prior_mean) - k)
        weight = self._weight()
        precision = self._prior_precision[k:, k:] + weight * self.gram[k:, k:]
        rhs = weight * (self.moment[k:] - self.gram[k:, :k].dot(x))
        return np.linalg.solve(precision, rhs)

    def _bounded(self, x: np.ndarray) -> np.ndarray:
        """The model parameters within their bounds: link scales clipped to SCALE_BOUNDS; a payload
        halved until the last link stays a rigid body (:func:`physically_consistent`) with its
        mass within SCALE_BOUNDS of the prior's, and dropped if that does not happen."""
        x = x.copy()
        n = self.n
        x[:n] = np.clip(x[:n], *SCALE_BOUNDS)
        if self.payload:
            base, mass = self._phi[-1] * x[n - 1], self._phi[-1, 0]
            for _ in range(_SHRINK_STEPS):
                last = base + x[n:]
                if SCALE_BOUNDS[0] * mass <= last[0] <= SCALE_BOUNDS[1] * mass and physically_consistent(last):
                    break
                x[n:] *= 0.5
            else:
                x[n:] = 0.0
        return x

    def state_dict(self) -> dict[str, np.ndarray]:
        """A copy of the estimator's state."""
        return {k: np.array(getattr(self, k), dtype=float, copy=True) for k in self.state_keys}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore a state from :meth:`state_dict`."""
        for k in self.state_keys:
            setattr(self, k, np.array(state[k], dtype=float, copy=True))
