"""Identification of an elastic-joint arm's drive: spring stiffness K and motor inertia B.

Paper E's controllers use K and B of the description (E(3)); a real drive's springs and
rotors differ from it, and neither the link-side energy balance (:mod:`baselines.adaptation`,
which reads the spring torque through K) nor a residual sees that error. The motor side
measures it: each motor obeys E(3b),

    B_i θ̈_i = τ_m,i − K_i (θ_i − q_i),

with the motor's own command τ_m and the measured motor and link angles, two unknowns per
joint and no coupling between joints (the motors are decoupled from the links, E(3)).

**Momentum balance** (no accelerations needed). For a weight w(t) that rises linearly from 0
to 1 over a block A of the window, stays 1, and falls to 0 over a block B (integrate w θ̈ by
parts),

    B_i (θ̇̄_i,B − θ̇̄_i,A) + K_i ∫ w (θ_i − q_i) dt = ∫ w τ_m,i dt,

with θ̇̄ the mean measured motor velocity over a block (which divides the measurement noise
by about √(samples)). The command is held over a control period, so ∫ w τ_m dt is exact with
w at each period's middle; the deflection's and the blocks' velocity integrals are the
trapezoid of their samples per period (θ̈ steps with the command at every sample, so θ̇
kinks there: the trapezoid's error is third order per period, Simpson's rule across the kinks
is wrong by far more; what is left biases K and B by up to 8e-5 on ElasticArm's nominal
cycle). Windows follow each other without overlap, each adds one row per joint.

**An unknown delay.** A motor that applies the command of s control periods earlier makes
the balance with the command as sent wrong, and the error goes into K and B (under
``delay-3``, 5 % on ElasticArm's third joint, and the energy error from 0.025 to 0.047 J on
the mean of five starts, 5.4× on one). A first-order correction, d (τ̄_m,A − τ̄_m,B) with d a
nuisance parameter, is not enough (K3 stayed 5 % off): the sampled torque loop's command
changes within a few periods. The balance is kept for every whole delay s = 0 …
:data:`MAX_DELAY` periods at once (the same rows, ∫ w τ_m(t − s Δt) dt on the right), and the
delay whose fit leaves the smallest residual over all joints is the drive's (on ElasticArm's
cycle the fit's residual is 3e-6 of the balance's size without a delay, and 2e-3 under
``delay-3`` with the command as sent).

**Estimate.** Per joint the posterior mean under a Gaussian prior at the description's
(B_i, K_i), each of relative standard deviation ``prior_std``, from the accumulated normal
equations; σ_b², the variance of one window's balance, is the mean square residual of all
windows at the last estimate, never below ``noise``². A parameter moves the controller's
drive only once its posterior relative standard deviation is below ``threshold`` (K only once
every joint's is, since the set point depends on all of them), and only
when it differs from the value in use by more than :data:`SIGNIFICANT` of those deviations
and by more than :data:`RESOLUTION` of the description's value (below that the difference is
the balance's discretization bias: on ElasticArm's nominal drive, acting on it every window
tripled the energy error, to 1.4e-4 J); until then it keeps the description's value.

**What it assumes, and where it fails.** No motor friction (E(3b) has none: a friction
torque on the rotor would be read as part of K's or B's work), a delay of whole control
periods up to MAX_DELAY (a fraction of a period is left in the residual and the estimates),
and a rotor axis fixed in the world (E(3)'s decoupled motors). At rest the balance reads K
from the static deflection alone: B is not seen until the motor accelerates.
"""

from __future__ import annotations

import numpy as np

__all__ = ["DriveBalanceEstimator", "MAX_DELAY"]

#: the longest delay [control periods] between a command and the motor torque it becomes that
#: the balance considers
MAX_DELAY = 5
#: posterior standard deviations by which an estimate must differ from the drive in use to replace it
SIGNIFICANT = 3.0
#: the smallest relative change of K or B acted on: the balance's discretization bias is up to
#: 8e-5, and ElasticArm's energy is that sensitive to K (0.1 J at a 10 % error)
RESOLUTION = 1e-3


class DriveBalanceEstimator:
    """(B, K) per joint from the motor's momentum balance (module docstring).

    Args:
        stiffness: the description's K [N m/rad] per joint (the prior mean).
        motor_inertia: the description's B [kg m²] per joint (the prior mean).
        dt: control period [s].
        window: ticks per window (even, > 2 blend).
        blend: ticks of each of the rising and falling blocks.
        prior_std: relative prior standard deviation of K and B.
        noise: floor of one window's balance standard deviation [N m s].
        threshold: posterior relative standard deviation below which a parameter is used.
    """

    state_keys = ("normal", "moment", "square", "rows", "estimate", "in_use", "delay", "_acc", "_work", "_sent")

    def __init__(self, stiffness: np.ndarray, motor_inertia: np.ndarray, dt: float, window: int, blend: int,
                 prior_std: float, noise: float, threshold: float):
        #: the description's (B, K) per joint (n × 2)
        self.prior = np.stack([np.asarray(motor_inertia, dtype=float), np.asarray(stiffness, dtype=float)], axis=1)
        self.prior.setflags(write=False)
        self._prior_precision = 1.0 / (prior_std * self.prior) ** 2  # n × 2, diagonal per joint
        self.dt, self.window, self.blend = dt, window, blend
        self.noise, self.threshold = noise, threshold
        ramp = (np.arange(blend) + 0.5) / blend
        #: w at the middle of each period of a window (∫ w τ_m dt is exact with it)
        self._w = np.concatenate([ramp, np.ones(window - 2 * blend), ramp[::-1]])
        self.reset()

    def reset(self) -> None:
        n, delays = self.prior.shape[0], MAX_DELAY + 1
        #: per joint Σ r rᵀ (n × 2 × 2); per delay and joint Σ r b (delays × n × 2) and Σ b² (delays × n)
        self.normal = np.zeros((n, 2, 2))
        self.moment = np.zeros((delays, n, 2))
        self.square = np.zeros((delays, n))
        self.rows = np.zeros(1)
        #: the posterior mean at the chosen delay (n × 2: B, K)
        self.estimate = self.prior.copy()
        #: what the drive model uses (n × 2: B, K): the estimate where it is determined, else the prior
        self.in_use = self.prior.copy()
        #: the delay [control periods] whose balance fits best
        self.delay = np.zeros(1)
        # the open window: [sample index, ∫ w (θ − q) dt, ∫_A θ̇ dt, ∫_B θ̇ dt, the last θ̇,
        # the last deflection], and ∫ w τ_m(t − s Δt) dt per delay s
        self._acc = np.zeros((6, n))
        self._work = np.zeros((delays, n))
        # the commands of the last MAX_DELAY + 1 periods, the newest first
        self._sent = np.zeros((delays, n))

    def start_torque(self, tau: np.ndarray) -> None:
        """The motor command [N m] sent at this tick, held until the next (a later call at the
        same tick, with a residual added, replaces it)."""
        self._sent[0] = tau

    def tick(self, theta_dot: np.ndarray, deflection: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Add the sample at the end of the held period; at a window's end, the (B, K) the drive
        model should use, else None."""
        acc = self._acc
        k = int(acc[0, 0])
        if k > 0:  # the period from the last sample to this one
            w = self._w[k - 1]
            self._work += w * self.dt * self._sent  # the command of s periods earlier, per delay s
            acc[1] += w * self.dt * 0.5 * (acc[5] + deflection)
            mean_v = 0.5 * self.dt * (acc[4] + theta_dot)
            if k <= self.blend:
                acc[2] += mean_v
            if k > self.window - self.blend:
                acc[3] += mean_v
        acc[4], acc[5] = theta_dot, deflection
        self._sent[1:] = self._sent[:-1]  # the slot of this tick's command (numpy copies overlapping slices)
        if k < self.window:
            acc[0] = k + 1
            return None
        block = self.blend * self.dt
        rows = np.stack([(acc[3] - acc[2]) / block, acc[1]], axis=1)  # n × 2
        self.normal += rows[:, :, None] * rows[:, None, :]
        self.moment += rows[None] * self._work[:, :, None]
        self.square += self._work**2
        self.rows += 1.0
        acc[1:4] = 0.0  # the next window starts at this sample
        acc[0] = 1
        self._work[:] = 0.0
        return self._update()

    def _update(self) -> tuple[np.ndarray, np.ndarray]:
        # the fit at each delay, and its residual summed over the joints: the drive's delay is the best
        fits = [self._posterior(s) for s in range(MAX_DELAY + 1)]
        s = int(np.argmin([self._residual(s, mean).sum() for s, (mean, _) in enumerate(fits)]))
        self.delay[:] = s
        self.estimate, covariance = fits[s]
        std = np.sqrt(np.einsum("ijj->ij", covariance))
        # a determined estimate replaces what is in use once it differs by more than its own
        # uncertainty allows: every change re-solves the law's set point and loop (a small jump)
        step = np.maximum(SIGNIFICANT * std, RESOLUTION * self.prior)
        determined = std < self.threshold * self.prior
        # K moves as a whole: η_d and the springs' equilibrium depend on every joint's, and a
        # part of it corrected is worse than none (ElasticArm under softer springs and noise,
        # joints 1-2 corrected and 3 not: 0.27 J against 0.10 J uncorrected)
        determined[:, 1] = determined[:, 1].all()
        moved = determined & (np.abs(self.estimate - self.in_use) > step)
        self.in_use = np.where(moved, self.estimate, self.in_use)
        return self.in_use[:, 0], self.in_use[:, 1]

    def _residual(self, s: int, x: np.ndarray) -> np.ndarray:
        """Mean square residual per joint of the windows' balance at delay s and parameters x."""
        return (self.square[s] - 2.0 * np.einsum("ij,ij->i", x, self.moment[s])
                + np.einsum("ij,ijk,ik->i", x, self.normal, x)) / self.rows

    def _posterior(self, s: int) -> tuple[np.ndarray, np.ndarray]:
        """(mean, covariance) per joint at delay s, σ_b² from the residual at the last estimate."""
        variance = np.maximum(self._residual(s, self.estimate), self.noise**2)
        precision = self.normal / variance[:, None, None] + np.einsum("ij,jk->ijk", self._prior_precision, np.eye(2))
        covariance = np.linalg.inv(precision)
        rhs = self.moment[s] / variance[:, None] + self._prior_precision * self.prior
        return np.einsum("ijk,ik->ij", covariance, rhs), covariance

    def state_dict(self) -> dict[str, np.ndarray]:
        return {key: np.array(getattr(self, key)) for key in self.state_keys}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        for key in self.state_keys:
            setattr(self, key, np.array(state[key], dtype=float))
