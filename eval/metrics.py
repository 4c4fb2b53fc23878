"""Episode metrics. Names are part of the output contract (``episodes.jsonl``).

Final window: the last ``FINAL_WINDOW`` = 20 % of the episode (of each constant-H_d segment
for the per-phase metrics). Units in brackets.

- ``energy_rmse`` [J]: RMS of H − H_d over the final window.
- ``H_final_mean`` [J]: mean of H over the final window.
- ``constraint_rmse`` [units of x: rad for FrictionArm; m and rad mixed for ElasticArm]:
  RMS of ‖x‖ over the final window.
- ``convergence_time`` [s]: the earliest time after which |H − H_d| ≤ max(5 % H_d, 5 mJ) and
  ‖x‖ ≤ 5e-3 hold for the rest of the episode; null if they do not hold at the end.
- ``torque_sq_integral`` [N² m² s]: ∫ ‖u‖² dt of the applied torques.
- ``motor_work_pos`` [J]: ∫ max(0, uᵀω_motor) dt, the positive mechanical work of the motors.
- ``peak_torque`` [N m]: max_t,i |u_i|.
- ``motor_power_final`` [W]: mean of max(0, uᵀω_motor) over the final window, the motors'
  positive power on the orbit (what sustaining the oscillation costs).
- ``phases``: one entry per constant-H_d segment of the schedule, with ``H_d``, ``start``,
  ``stop`` [s] and ``energy_rmse``, ``H_final_mean``, ``constraint_rmse`` over that segment's
  final window, plus ``motor_power_final`` over that window.
- ``ke_constraint_settle_time`` [s]: the time after which the constraint-space kinetic
  energy ½ ẋᵀΛxẋ stays below 1 % of its peak over the episode (Paper E Figs. 7-8); the
  nullspace part ½ Λn v² oscillates with the motion, so it is plotted, not scored.
- ``orbit_error`` [rad]: RMS over the final window of the phase-free distance of the link state
  to the desired orbit L_d at H_d (:mod:`lc_envs.orbit`: d² = ‖Δq‖² + ‖Δq̇‖²/ω², ω = 2π/T of
  the reference orbit); also per phase.
- ``period`` [s] and ``amplitude`` [rad] of the oscillating coordinate s = Z(q̄)·(q − q̄) over
  the final window (amplitude: half its peak-to-peak range); null without an oscillation.
- ``floquet_max``: the largest non-trivial Floquet multiplier magnitude of the closed loop
  (:mod:`eval.floquet`), computed once per case and copied into each of its episodes, and
  ``floquet_check``: its evidence (the largest multiplier at two perturbation sizes, the
  decay rate of a followed perturbation, passed, and the reason where floquet_max is null).
- ``contraction_rate``: the contraction per period of finite perturbations of the settled
  cycle (:mod:`eval.floquet`: the median over seeded directions and two sizes, followed over
  several periods), computed once per case like ``floquet_max`` and defined where the return
  map is not differentiable (Coulomb friction); ``contraction_check``: the rate of each
  perturbation, their range and count, and the reason where it is null. On a smooth orbit it
  agrees with ``floquet_max``.
- ``cycle_reached`` (1 or 0; its mean over seeds is a success fraction): the episode did not
  diverge, the arm oscillates (``period`` is not null) and over the final window
  |H_final_mean − H_d| ≤ 5 % H_d and constraint_rmse ≤ 1e-3 (``CYCLE_ENERGY_TOL``,
  ``CYCLE_CONSTRAINT_TOL``), the criterion of the envelope maps. Energy and orbit error alone
  cannot tell the cycle from an arm that friction holds at rest at a turning point of L_d
  (H = H_d, distance 0): the period can.
- ``diverged`` (bool) and ``truncation_reason``. A diverged episode has no final window and
  no complete effort: every other metric is null (the reason is ``truncation_reason``), and
  ``cycle_reached`` is 0; summaries count such episodes in their ``diverged`` column.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from eval.trajectory import Trajectory
from lc_envs.orbit import ReferenceOrbit
from lc_envs.schedule import EnergySchedule

__all__ = ["FINAL_WINDOW", "METRIC_DEFINITIONS", "METRIC_NAMES", "METRIC_UNITS", "NULL_REASONS", "episode_metrics",
           "null_reason", "oscillation_period_amplitude"]

FINAL_WINDOW = 0.2
ENERGY_TOL_REL, ENERGY_TOL_ABS, CONSTRAINT_TOL = 0.05, 0.005, 5e-3
KE_SETTLE_FRACTION = 0.01
CYCLE_ENERGY_TOL, CYCLE_CONSTRAINT_TOL = 0.05, 1e-3

#: scalar metrics every episode has (null where undefined)
METRIC_NAMES = ("energy_rmse", "H_final_mean", "constraint_rmse", "convergence_time", "torque_sq_integral",
                "motor_work_pos", "peak_torque", "motor_power_final", "ke_constraint_settle_time", "orbit_error",
                "period", "amplitude", "floquet_max", "contraction_rate", "cycle_reached")
#: the unit of each metric, for table headers
METRIC_UNITS = {"energy_rmse": "J", "H_final_mean": "J", "constraint_rmse": "units of x", "convergence_time": "s",
                "torque_sq_integral": "N² m² s", "motor_work_pos": "J", "peak_torque": "N m", "motor_power_final": "W",
                "ke_constraint_settle_time": "s", "orbit_error": "rad", "period": "s", "amplitude": "rad",
                "floquet_max": "–", "contraction_rate": "–", "cycle_reached": "–"}


#: one line per metric, for the legends of the tables (the module docstring has the details)
METRIC_DEFINITIONS = {
    "cycle_reached": "fraction of episodes that reached the limit cycle: oscillating, |H_final_mean − H_d| ≤ 5 % H_d "
                     "and constraint_rmse ≤ 1e-3 over the final window",
    "energy_rmse": "RMS of H − H_d over the final window (the last 20 % of the episode)",
    "H_final_mean": "mean of H over the final window",
    "constraint_rmse": "RMS of ‖x‖ over the final window, in the units of the plant's constraint coordinates",
    "orbit_error": "RMS over the final window of the phase-free distance of (q, q̇) to the desired orbit",
    "period": "period of the oscillation in the final window",
    "amplitude": "half the peak-to-peak range of the oscillating coordinate in the final window",
    "floquet_max": "largest non-trivial Floquet multiplier magnitude of the closed loop (< 1: the cycle attracts)",
    "contraction_rate": "what is left per period of a finite perturbation of the cycle (median over perturbations; "
                        "< 1: the cycle attracts; defined where floquet_max is not)",
    "convergence_time": "time after which |H − H_d| ≤ max(5 % H_d, 5 mJ) and ‖x‖ ≤ 5e-3 hold to the end",
    "torque_sq_integral": "∫ ‖u‖² dt of the applied torques",
    "motor_work_pos": "∫ max(0, uᵀω) dt, the motors' positive work",
    "motor_power_final": "mean positive motor power over the final window",
    "peak_torque": "largest applied torque",
    "ke_constraint_settle_time": "time after which ½ ẋᵀΛxẋ stays below 1 % of its peak",
}
#: why a metric is null in an episode that did not diverge (floquet_max carries its own reason)
NULL_REASONS = {
    "period": "no oscillation in the final window",
    "amplitude": "no oscillation in the final window",
    "orbit_error": "no reference orbit at the final H_d",
    "convergence_time": "not within the tolerances at the end of the episode",
    "ke_constraint_settle_time": "the constraint-space kinetic energy is above 1 % of its peak at the end",
}


def null_reason(metric: str, metrics: dict[str, Any]) -> str | None:
    """Why ``metric`` is null in one episode's ``metrics`` (None if it is not null)."""
    if metrics.get(metric) is not None:
        return None
    if metrics.get("diverged"):
        return "the episode diverged"
    if metric in ("floquet_max", "contraction_rate"):
        check = metrics.get("floquet_check" if metric == "floquet_max" else "contraction_check") or {}
        return check.get("reason") or "no reason recorded"
    if metric in ("period", "amplitude") and metrics.get("orbit_error") is None:
        return NULL_REASONS["orbit_error"]
    return NULL_REASONS.get(metric, "undefined for this episode")


def _window(t: np.ndarray, start: float, stop: float) -> np.ndarray:
    """Mask of the final FINAL_WINDOW fraction of [start, stop]."""
    return (t >= stop - FINAL_WINDOW * (stop - start) - 1e-12) & (t <= stop + 1e-12)


def _window_metrics(traj: Trajectory, mask: np.ndarray, orbit: ReferenceOrbit | None) -> dict[str, float]:
    h, h_d = traj.H[mask], traj.H_d[mask]
    xnorm2 = np.sum(traj.x[mask] ** 2, axis=1)
    out = {
        "energy_rmse": float(np.sqrt(np.mean((h - h_d) ** 2))),
        "H_final_mean": float(np.mean(h)),
        "constraint_rmse": float(np.sqrt(np.mean(xnorm2))),
        "motor_power_final": float(np.mean(np.maximum(traj.motor_power[mask], 0.0))),
    }
    if orbit is not None:
        out["orbit_error"] = float(np.sqrt(np.mean(orbit.distance(traj.q[mask], traj.qdot[mask]) ** 2)))
    return out


def _last_violation_time(t: np.ndarray, ok: np.ndarray) -> float | None:
    """Earliest time from which ``ok`` holds until the end; None if it fails at the end."""
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return float(t[0] if len(bad) == 0 else t[bad[-1] + 1])


def episode_metrics(traj: Trajectory, orbits: dict[float, ReferenceOrbit] | None = None,
                    floquet: dict[str, Any] | None = None) -> dict[str, Any]:
    """All metrics of one episode (see the module docstring).

    Args:
        traj: the recorded episode.
        orbits: reference orbit per H_d value of the schedule (orbit metrics are null without).
        floquet: the case's ``floquet_max``, ``contraction_rate`` and their checks, copied into the metrics
            (null without).
    """
    orbits = orbits or {}
    t = traj.t
    end = float(t[-1])
    out: dict[str, Any] = {"diverged": bool(traj.truncation_reason and traj.truncation_reason.startswith("diverged")),
                           "truncation_reason": traj.truncation_reason}
    final = _window(t, float(t[0]), end)
    final_orbit = orbits.get(float(traj.H_d[-1]))
    out.update(_window_metrics(traj, final, final_orbit))
    out.setdefault("orbit_error", None)
    out["period"], out["amplitude"] = (oscillation_period_amplitude(t[final], traj.q[final], final_orbit)
                                       if final_orbit is not None else (None, None))
    floquet = floquet or {}
    out["floquet_max"] = floquet.get("floquet_max")
    out["floquet_check"] = floquet.get("floquet_check", {"reason": "not computed in this run"})
    out["contraction_rate"] = floquet.get("contraction_rate")
    out["contraction_check"] = floquet.get("contraction_check", {"reason": "not computed in this run"})
    tol_h = np.maximum(ENERGY_TOL_REL * traj.H_d, ENERGY_TOL_ABS)
    ok = (np.abs(traj.H - traj.H_d) <= tol_h) & (np.linalg.norm(traj.x, axis=1) <= CONSTRAINT_TOL)
    out["convergence_time"] = _last_violation_time(t, ok)
    out["torque_sq_integral"] = traj.torque_sq_integral
    out["motor_work_pos"] = traj.motor_work_pos
    out["peak_torque"] = traj.peak_torque
    ke = traj.ke_constraint
    out["ke_constraint_settle_time"] = _last_violation_time(t, ke <= KE_SETTLE_FRACTION * ke.max()) \
        if ke.max() > 0 else float(t[0])
    phases = []
    for start, stop, h_d in EnergySchedule(traj.schedule).segments(end):
        mask = _window(t, start, stop)
        if mask.sum() >= 2:
            phases.append({"H_d": h_d, "start": start, "stop": stop,
                           **_window_metrics(traj, mask, orbits.get(float(h_d)))})
    out["phases"] = phases
    h_d_final = float(traj.H_d[-1])
    # an oscillation is required: an arm held by stiction at a turning point of L_d has H = H_d,
    # x = 0 and a zero distance to the orbit, but no cycle
    out["cycle_reached"] = float(not out["diverged"] and h_d_final > 0.0 and out["period"] is not None
                                 and abs(out["H_final_mean"] - h_d_final) <= CYCLE_ENERGY_TOL * h_d_final
                                 and out["constraint_rmse"] <= CYCLE_CONSTRAINT_TOL)
    if out["diverged"]:  # values of the part before the divergence would pass for the episode's
        kept = ("diverged", "truncation_reason", "cycle_reached", "floquet_max", "floquet_check", "contraction_rate",
                "contraction_check")
        out = {k: (v if k in kept else None) for k, v in out.items()}
        out["phases"] = []
    return out



def oscillation_period_amplitude(t: np.ndarray, q: np.ndarray, orbit: ReferenceOrbit,
                                 min_amplitude: float = 1e-4) -> tuple[float | None, float | None]:
    """(period [s], amplitude [rad]) of s(t) = Z(q̄)·(q(t) − q̄), the oscillating coordinate.

    The amplitude is half the peak-to-peak range of s; the period the mean time between
    upward crossings of its mean value. Both are None when there is no oscillation
    (amplitude below ``min_amplitude`` or fewer than two crossings).
    """
    s = orbit.section(q)
    amplitude = 0.5 * float(s.max() - s.min())
    if amplitude < min_amplitude:
        return None, None
    c = s - s.mean()
    up = np.flatnonzero((c[:-1] < 0) & (c[1:] >= 0))
    if len(up) < 2:
        return None, amplitude
    crossing_times = t[up] - c[up] * (t[up + 1] - t[up]) / (c[up + 1] - c[up])
    return float(np.mean(np.diff(crossing_times))), amplitude
