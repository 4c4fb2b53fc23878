"""Floquet multipliers of a closed-loop limit cycle from the Jacobian of a Poincaré return map.

Section: Σ = {s(q) = Z(q̄)·(q − q̄) = 0, ṡ > 0}, the oscillating coordinate passing upwards
through the potential's minimum (the fastest point of the orbit). The return map P sends a
state just after a crossing to the state at the next crossing (linear interpolation
between the two control ticks around it).

Its Jacobian is estimated by central finite differences: from a state x* on the converged
orbit, each plant coordinate in turn is perturbed by ±δ, the state is set through the
environment (``env.reset(options=...)``) and the controller's internal state is restored to
its value at x*, and the closed loop runs to the next crossing. For the full-dimensional
first-return map the eigenvalues of DP are the Floquet multipliers, with the trivial one
(along the flow) replaced by 0; ``floquet_max`` is the largest magnitude (< 1: the cycle
attracts, measured per period).

Plant coordinates are perturbed, the controller's internal state is not: for controllers
without internal state (``rigid-lc``, ``cascaded``) DP is the closed loop's return map; for
dynamic controllers it is the plant block of it, which leaves out the neutral directions
(multiplier 1) of their adaptive parameters and integrators. The estimate is computed at
the final H_d of the case, after letting the closed loop settle without pushes or
observation noise; it is None when no oscillation is sustained.

The core (:func:`return_map_jacobian`) works on any stepped system; tests check it on the
mass-spring system of Paper E Sec. II with u = −K_H H̃ q̇, whose non-trivial multiplier is
exp(−K_H H_d T / m).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["FloquetResult", "return_map_jacobian", "closed_loop_floquet"]


@dataclass
class FloquetResult:
    multipliers: np.ndarray  # eigenvalues of DP (complex), largest magnitude first
    period: float  # return time of x* [s]
    jacobian: np.ndarray

    @property
    def max_magnitude(self) -> float:
        return float(np.abs(self.multipliers[0]))


def _run_to_crossing(set_state: Callable[[np.ndarray], None], step: Callable[[], np.ndarray],
                     section: Callable[[np.ndarray], float], x0: np.ndarray, dt: float, min_time: float,
                     max_time: float) -> tuple[np.ndarray, float] | None:
    """Run from x0 to the first upward crossing of the section after ``min_time``."""
    set_state(x0)
    x_prev, s_prev, t = x0, section(x0), 0.0
    while t < max_time:
        x = step()
        t += dt
        s = section(x)
        if t > min_time and s_prev < 0.0 <= s:
            f = -s_prev / (s - s_prev)
            return x_prev + f * (x - x_prev), t - dt + f * dt
        x_prev, s_prev = x, s
    return None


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
    reference = _run_to_crossing(set_state, step, section, x_star, dt, 0.5 * period_guess, 3.0 * period_guess)
    if reference is None:
        return None
    columns = []
    for i in range(len(x_star)):
        e = np.zeros_like(x_star)
        e[i] = delta[i]
        plus = _run_to_crossing(set_state, step, section, x_star + e, dt, 0.5 * period_guess, 3.0 * period_guess)
        minus = _run_to_crossing(set_state, step, section, x_star - e, dt, 0.5 * period_guess, 3.0 * period_guess)
        if plus is None or minus is None:
            return None
        columns.append((plus[0] - minus[0]) / (2.0 * delta[i]))
    jac = np.column_stack(columns)
    eig = np.linalg.eigvals(jac)
    return FloquetResult(eig[np.argsort(-np.abs(eig))], reference[1], jac)


def closed_loop_floquet(env, policy, settle_seconds: float, seed: int = 0, delta: float = 1e-5,
                        min_amplitude: float = 1e-3) -> FloquetResult | None:
    """Floquet multipliers of ``policy`` in the lc_envs environment ``env`` (see the module docstring).

    ``env`` should have a constant H_d, no pushes and no observation noise.
    """
    plant = env.unwrapped
    orbit = plant.task.reference_orbit(plant.task.schedule(0.0))
    if orbit.period is None:
        return None
    slices = {k: s for k, s in plant.obs_slices.items() if k != "H_d"}
    n_state = max(s.stop for s in slices.values())

    def section(x):
        return float(orbit.section(x[slices["q"]]))

    obs, _ = env.reset(seed=seed)
    policy.reset(obs)
    dt = plant.control_dt
    for _ in range(int(round(settle_seconds / dt))):
        obs, _, _, truncated, info = env.step(policy.act(obs))
        if truncated:
            return None
    # the closed loop must oscillate: find the next upward crossing
    s_prev = section(obs)
    span = []
    for _ in range(int(round(3.0 * orbit.period / dt))):
        obs, _, _, truncated, _ = env.step(policy.act(obs))
        if truncated:
            return None
        s = section(obs)
        span.append(s)
        if s_prev < 0.0 <= s and 0.5 * (max(span) - min(span)) >= min_amplitude:
            break
        s_prev = s
    else:
        return None
    x_star = obs[:n_state].copy()
    ctrl_state = policy.state_dict()
    pending = plant.pending_actions()

    current = {"obs": obs}

    def set_state(x):
        options = {k: x[s] for k, s in slices.items()}
        if pending:
            options["pending_actions"] = pending
        current["obs"], _ = env.reset(seed=seed, options=options)
        policy.load_state_dict(ctrl_state)

    def step():
        current["obs"], *_ = env.step(policy.act(current["obs"]))
        return current["obs"][:n_state].copy()

    return return_map_jacobian(set_state, step, section, x_star, dt, orbit.period, delta)
