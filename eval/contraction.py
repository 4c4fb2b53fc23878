"""The contraction rate of a limit cycle: how much of a finite perturbation is left per period.

Where the multiplier does not exist (a return map that is not differentiable), the rate of
convergence still does: the **contraction rate** follows
finite perturbations (``CONTRACTION_DIRECTIONS`` seeded random directions at each of the
``CONTRACTION_SIZES``) over ``DECAY_RETURNS`` periods and fits the decay per period of each
(log‖x_k − x*_k‖ against the return k, the first return left out as the transient of the
fast modes when enough returns remain). The rate is the median over the perturbations, and
its evidence (``contraction_check``) the rate of each, their range and the count; it is
None, with the reason, when fewer than ``CONTRACTION_MIN_RATES`` perturbations could be
followed over two returns. On a smooth orbit it agrees with ``floquet_max`` (tested).

The pieces shared with the Floquet estimate (:mod:`eval.floquet`) are here too: the
crossings of the section and the fit of a followed perturbation's decay.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["CONTRACTION_SIZES", "DECAY_FLOOR", "DECAY_RETURNS", "contraction_rate", "crossings", "fitted_rate"]

#: returns a perturbation is followed over
DECAY_RETURNS = 8
#: returns whose deviation fell below this fraction of the start are noise, not decay (the
#: Floquet estimate's check of its multiplier)
DECAY_FLOOR = 1e-6
#: the finite perturbations of the contraction rate: sizes (state units: rad, rad/s), seeded
#: random directions per size, and the fewest followed perturbations that give a rate
CONTRACTION_SIZES = (5e-3, 1e-2)
CONTRACTION_DIRECTIONS = 2
CONTRACTION_MIN_RATES = 3
#: a followed perturbation that has shrunk below this fraction of its size is at the level of
#: what the closed loop itself scatters between returns (the section's interpolation, the
#: controllers' solver tolerances; about 1e-2 of a 2e-3 perturbation on ElasticArm), not decaying
CONTRACTION_FLOOR = 0.01


def crossings(set_state, step, section, x0, dt, period_guess, count) -> list[tuple[np.ndarray, float]] | None:
    """From x0, the (interpolated state, time) of the next ``count`` upward crossings of the
    section, each at least half a period after the last; None if one does not come."""
    set_state(x0)
    out, last, t = [], 0.0, 0.0
    x_prev, s_prev = x0, section(x0)
    while len(out) < count:
        x = step()
        t += dt
        s = section(x)
        if t - last > 0.5 * period_guess and s_prev < 0.0 <= s:
            f = -s_prev / (s - s_prev)
            last = t - dt + f * dt
            out.append((x_prev + f * (x - x_prev), last))
        elif t - last > 3.0 * period_guess:
            return None
        x_prev, s_prev = x, s
    return out


def fitted_rate(perturbed, reference, floor: float, skip_transient: bool) -> float | None:
    """exp of the least-squares slope of log‖x_k − x*_k‖ over the returns k before the
    deviation falls below ``floor`` (without the first return, where ``skip_transient`` and
    at least three remain); None with fewer than two usable returns."""
    distance = np.array([np.linalg.norm(p[0] - r[0]) for p, r in zip(perturbed, reference, strict=True)])
    usable = np.flatnonzero(distance > floor)
    if len(usable) == 0:
        return None
    usable = usable[: np.argmax(np.diff(np.append(usable, -1)) != 1) + 1]  # the first unbroken run of returns
    if skip_transient and len(usable) >= 4 and usable[0] == 0:
        usable = usable[1:]
    if len(usable) < 2:
        return None
    k = usable + 1.0
    slope = np.polyfit(k, np.log(distance[usable]), 1)[0]
    return float(np.exp(slope))


def contraction_rate(set_state, step, section, x_star, dt, period_guess) -> tuple[float | None, dict[str, Any]]:
    """The contraction per period of finite perturbations of x* (module docstring): the
    median rate and its evidence, or None and the reason."""
    reference = crossings(set_state, step, section, x_star, dt, period_guess, DECAY_RETURNS)
    if reference is None:
        return None, {"reason": "the unperturbed loop does not return to the section"}
    rng = np.random.default_rng(0)  # the same directions for every case
    entries = []
    for size in CONTRACTION_SIZES:
        for _ in range(CONTRACTION_DIRECTIONS):
            direction = rng.standard_normal(len(x_star))
            perturbed = crossings(set_state, step, section, x_star + size * direction / np.linalg.norm(direction),
                                   dt, period_guess, DECAY_RETURNS)
            rate = None if perturbed is None else fitted_rate(perturbed, reference, CONTRACTION_FLOOR * size,
                                                               skip_transient=True)
            entries.append({"size": size, "rate": rate})
    rates = [e["rate"] for e in entries if e["rate"] is not None]
    check: dict[str, Any] = {"returns": DECAY_RETURNS, "perturbations": entries, "n": len(rates),
                             "min": min(rates, default=None), "max": max(rates, default=None), "reason": None}
    if len(rates) < CONTRACTION_MIN_RATES:
        check["reason"] = (f"only {len(rates)} of {len(entries)} finite perturbations could be followed over two "
                           "returns (they left the cycle or decayed into the noise at once)")
        return None, check
    return float(np.median(rates)), check
