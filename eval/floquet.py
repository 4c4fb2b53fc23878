"""Floquet multipliers of a closed-loop limit cycle, with the evidence that they exist.

Section: Σ = {s(q) = Z(q̄)·(q − q̄) = 0, ṡ > 0}, the oscillating coordinate passing upwards
through the potential's minimum (the fastest point of the orbit). The return map P sends a
state just after a crossing to the state at the next crossing (linear interpolation
between the two control ticks around it).

The Jacobian DP is estimated by central differences: from a state x* on the converged
orbit, each plant coordinate in turn is perturbed by ±δ, the state is set through the
environment (``env.reset(options=...)``) with the policy's internal state restored to its
value at x* (and, for a residual design, the base controller's inside the wrapper), and
the closed loop runs to the next crossing. The eigenvalues of DP are the multipliers, the
trivial one (along the flow) 0; ``floquet_max`` is the largest magnitude (< 1: the cycle
attracts, measured per period). For dynamic controllers this is the plant block of the
return map, the controller's state carried along from its value on the orbit.

A multiplier is a derivative, and the closed loops here are not all smooth: Coulomb
friction sticks and slips at the velocity reversals, and the sampled sign functions of
Paper F's sliding PID and friction regressor switch from one tick to the next. A ±δ that
straddles such a switch gives a difference quotient of the jump, not of the map (the
cause of estimates that changed with the settling time: 0.11 and 4.0 for the same orbit at
δ = 1e-5). So the result carries its own evidence (``FloquetResult.check``):

1. DP at two perturbation sizes (``DELTAS``) must give the same largest multiplier within
   ``JACOBIAN_TOLERANCE`` (relative); otherwise the return map is not differentiable at the
   scale of the estimate, and ``floquet_max`` is None with that reason;
2. an independent estimate: a perturbation of size ``DECAY_SIZE`` along the dominant
   eigenvector is followed over several periods, and the fit of log‖x_k − x*_k‖ against the
   return k (the unperturbed run's returns x*_k) gives its decay rate per period, which
   must agree with ``floquet_max`` within ``DECAY_TOLERANCE``; otherwise None with the reason.

Where the multiplier does not exist (a return map that is not differentiable), the rate of
convergence still does: the contraction rate of finite perturbations (:mod:`eval.contraction`,
``FloquetResult.contraction``), which on a smooth orbit agrees with ``floquet_max``.

The estimate is computed at the final H_d of a case after letting the closed loop settle
without pushes or observation noise; it is None when no oscillation is sustained.

The core (:func:`return_map_jacobian`) works on any stepped system; tests check it on the
mass-spring system of Paper E Sec. II with u = −K_H H̃ q̇, whose non-trivial multiplier is
exp(−K_H H_d T / m).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from baselines.residual import ResidualEnv
from eval.contraction import DECAY_FLOOR, DECAY_RETURNS, contraction_rate, crossings, fitted_rate

__all__ = ["DELTAS", "FloquetResult", "closed_loop_floquet", "return_map_jacobian"]

#: perturbation sizes of the two Jacobians (state units: rad, rad/s)
DELTAS = (1e-3, 3e-3)
#: relative agreement of their largest multipliers
JACOBIAN_TOLERANCE = 0.02
#: size of the perturbation whose decay is followed (over DECAY_RETURNS returns), and the agreement
DECAY_SIZE = 2e-3
DECAY_TOLERANCE = 0.05


@dataclass
class FloquetResult:
    """Multipliers of DP (largest magnitude first) at the first perturbation size, the
    return time of x* [s], and the evidence (``check``)."""

    multipliers: np.ndarray
    period: float
    jacobian: np.ndarray
    check: dict[str, Any] = field(default_factory=dict)
    #: the contraction per period of finite perturbations (None with the reason in its check)
    contraction: float | None = None
    contraction_check: dict[str, Any] = field(default_factory=dict)

    @property
    def max_magnitude(self) -> float:
        return float(np.abs(self.multipliers[0]))

    @property
    def floquet_max(self) -> float | None:
        """The largest non-trivial multiplier magnitude, or None where the check failed."""
        return self.max_magnitude if self.check.get("passed", True) else None


def _jacobian(set_state, step, section, x_star, dt, period_guess, delta) -> np.ndarray | None:
    columns = []
    for i in range(len(x_star)):
        e = np.zeros_like(x_star)
        e[i] = delta[i]
        plus = crossings(set_state, step, section, x_star + e, dt, period_guess, 1)
        minus = crossings(set_state, step, section, x_star - e, dt, period_guess, 1)
        if plus is None or minus is None:
            return None
        columns.append((plus[0][0] - minus[0][0]) / (2.0 * delta[i]))
    return np.column_stack(columns)


def return_map_jacobian(set_state: Callable[[np.ndarray], None], step: Callable[[], np.ndarray],
                        section: Callable[[np.ndarray], float], x_star: np.ndarray, dt: float,
                        period_guess: float, delta: float | np.ndarray = 1e-5) -> FloquetResult | None:
    """DP at x* by central differences, and its eigenvalues.

    Args:
        set_state: puts the system (with everything not perturbed restored) into state x.
        step: advances one time step of ``dt`` and returns the new state.
        section: s(x); a crossing is s going from < 0 to >= 0.
        x_star: a state on the orbit just after a crossing.
        period_guess: rough period [s] (crossings before half of it are ignored).
        delta: perturbation size (scalar or per coordinate).
    """
    delta = np.broadcast_to(np.asarray(delta, dtype=float), x_star.shape)
    reference = crossings(set_state, step, section, x_star, dt, period_guess, 1)
    if reference is None:
        return None
    jac = _jacobian(set_state, step, section, x_star, dt, period_guess, delta)
    if jac is None:
        return None
    eig = np.linalg.eigvals(jac)
    return FloquetResult(eig[np.argsort(-np.abs(eig))], reference[0][1], jac)


def _decay_rate(set_state, step, section, x_star, direction, dt, period_guess) -> float | None:
    """Decay per period of a perturbation along ``direction``: the least-squares slope of
    log‖x_k − x*_k‖ over the returns k before it reaches the noise floor."""
    reference = crossings(set_state, step, section, x_star, dt, period_guess, DECAY_RETURNS)
    perturbed = crossings(set_state, step, section, x_star + DECAY_SIZE * direction, dt, period_guess,
                           DECAY_RETURNS)
    if reference is None or perturbed is None:
        return None
    return fitted_rate(perturbed, reference, DECAY_FLOOR * DECAY_SIZE, skip_transient=False)


def checked_floquet(set_state, step, section, x_star, dt, period_guess, contraction: bool = True
                    ) -> FloquetResult | None:
    """Multipliers at ``DELTAS[0]``, checked against ``DELTAS[1]`` and against the decay of a
    perturbation (module docstring), and with ``contraction`` the contraction rate of finite
    perturbations; None if the closed loop does not return to the section."""
    results = [return_map_jacobian(set_state, step, section, x_star, dt, period_guess, d) for d in DELTAS]
    if any(r is None for r in results):
        return None
    first = results[0]
    largest = [r.max_magnitude for r in results]
    spread = abs(largest[0] - largest[1]) / max(largest)
    check: dict[str, Any] = {"deltas": list(DELTAS), "max_by_delta": largest, "jacobian_spread": spread,
                             "decay_rate": None, "passed": True, "reason": None}
    if spread > JACOBIAN_TOLERANCE:
        check.update(passed=False, reason=(
            f"return map not differentiable at this orbit: largest multiplier {largest[0]:.3g} at delta "
            f"{DELTAS[0]:g}, {largest[1]:.3g} at {DELTAS[1]:g} "
            "(stick-slip, sampled sign switches, a piecewise-linear policy)"))
    vectors = np.linalg.eig(first.jacobian)[1]
    dominant = np.real(vectors[:, np.argmax(np.abs(np.linalg.eigvals(first.jacobian)))])
    rate = _decay_rate(set_state, step, section, x_star, dominant / np.linalg.norm(dominant), dt, period_guess)
    check["decay_rate"] = rate
    if check["passed"]:
        if rate is None:
            check.update(passed=False, reason="the decay of a perturbation could not be followed over two returns")
        elif abs(rate - largest[0]) > DECAY_TOLERANCE * max(largest[0], 0.1):
            check.update(passed=False, reason=(
                f"the decay of a perturbation, {rate:.3g} per period, disagrees with the largest multiplier "
                f"{largest[0]:.3g}"))
    first.check = check
    if contraction:
        first.contraction, first.contraction_check = contraction_rate(set_state, step, section, x_star, dt,
                                                                      period_guess)
    else:
        first.contraction_check = {"reason": "not computed"}
    return first


class _ClosedLoop:
    """A policy in an lc_envs environment as a stepped system on the plant state, with the
    policy's internal state (and a residual wrapper's base controller state) restored at
    every ``set_state``. An adapting controller's estimate is part of that restored state:
    its multipliers are those of the loop with the model it has at the crossing.

    One step is one control tick; the policy acts every ``hold`` ticks and its action is held
    in between, as a residual wrapper with ``action_repeat = hold`` holds it (the caller sets
    the wrapper to 1), so that section crossings are interpolated between control ticks, not
    between agent steps ``hold`` ticks apart. The hold restarts at every ``set_state``."""

    def __init__(self, env, policy, seed: int, hold: int = 1):
        self.env, self.policy, self.seed, self.hold = env, policy, seed, hold
        self._tick, self._action = 0, None
        self.plant = env.unwrapped.plant
        self.slices = {k: s for k, s in self.plant.obs_slices.items() if k != "H_d"}
        self.n_state = max(s.stop for s in self.slices.values())
        self.obs = None

    def state(self) -> np.ndarray:
        """The plant state."""
        return self.plant.plant_state()

    def freeze(self) -> None:
        """Record what ``set_state`` restores: the policy's state, the pending actions, and a residual
        environment's base, rule and gate."""
        self._policy_state = self.policy.state_dict()
        self._pending = self.plant.pending_actions()
        residual = _residual(self.env)
        self._base_state = None if residual is None else residual.base_state_dict()
        self._supervision_state = None if residual is None else residual.supervision_state_dict()

    def set_state(self, x: np.ndarray) -> None:
        options = {k: x[s] for k, s in self.slices.items()}
        if self._pending:
            options["pending_actions"] = self._pending
        if self._base_state is not None:
            options["base_state"] = self._base_state
        if self._supervision_state is not None:
            options["supervision_state"] = self._supervision_state
        self.obs, _ = self.env.reset(seed=self.seed, options=options)
        self.policy.load_state_dict(self._policy_state)
        self._tick = 0

    def advance(self) -> bool:
        """One control tick; False if the episode was truncated."""
        if self._tick % self.hold == 0:
            self._action = self.policy.act(self.obs)
        self._tick += 1
        self.obs, _, _, truncated, _ = self.env.step(self._action)
        return not truncated

    def step(self) -> np.ndarray:
        self.advance()
        return self.state()


def _residual(env) -> ResidualEnv | None:
    """The residual environment ``env`` is, or None for a plant."""
    return env.unwrapped if isinstance(env.unwrapped, ResidualEnv) else None


def closed_loop_floquet(env, policy, settle_seconds: float, seed: int = 0, min_amplitude: float = 1e-3,
                        contraction: bool = True) -> FloquetResult | None:
    """Checked Floquet multipliers of ``policy`` in the lc_envs environment ``env`` (see the module docstring).

    ``env`` should have a constant H_d, no pushes and no observation noise, and no step limit
    short of the settling and the return maps, counted in control ticks (e.g.
    ``max_episode_steps=-1``). None when the closed loop does not sustain an oscillation.
    ``contraction`` also estimates the contraction rate of finite perturbations. A
    residual environment's ``action_repeat`` is set to 1 while the estimate runs, the policy's
    action held for as many ticks instead (the same motion, section crossings resolved to the
    control tick rather than interpolated between agent steps 10 ms apart: docs/harness.md).
    """
    plant = env.unwrapped.plant
    policy.check_env(env)
    orbit = plant.task.reference_orbit(plant.task.schedule(0.0))
    if orbit.period is None:
        return None
    residual = _residual(env)
    hold = 1 if residual is None else residual.action_repeat
    if hold > 1:
        residual.action_repeat = 1
    try:
        return _settled_floquet(env, policy, seed, orbit, settle_seconds, min_amplitude, hold, contraction)
    finally:
        if hold > 1:
            residual.action_repeat = hold


def _settled_floquet(env, policy, seed, orbit, settle_seconds, min_amplitude, hold, contraction) -> FloquetResult | None:
    plant = env.unwrapped.plant
    loop = _ClosedLoop(env, policy, seed, hold)
    q_slice = loop.slices["q"]

    def section(x):
        return float(orbit.section(x[q_slice]))

    loop.obs, _ = env.reset(seed=seed)
    policy.reset(loop.obs)
    dt = plant.control_dt
    for _ in range(int(round(settle_seconds / dt))):
        if not loop.advance():
            return None
    # the closed loop must oscillate: find the next upward crossing
    s_prev = section(plant.plant_state())
    span = []
    for _ in range(int(round(3.0 * orbit.period / dt))):
        if not loop.advance():
            return None
        s = section(plant.plant_state())
        span.append(s)
        if s_prev < 0.0 <= s and 0.5 * (max(span) - min(span)) >= min_amplitude:
            break
        s_prev = s
    else:
        return None
    x_star = loop.state()
    loop.freeze()
    return checked_floquet(loop.set_state, loop.step, section, x_star, dt, orbit.period, contraction)
