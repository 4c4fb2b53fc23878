"""Aggregates over seeds: mean, std and a 95 % bootstrap confidence interval of every metric.

The interval is the percentile bootstrap of the mean (2000 resamples with a fixed seed, so
the same episodes give the same interval); with a single episode it collapses to the value.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from eval.metrics import METRIC_DEFINITIONS, METRIC_NAMES, METRIC_UNITS, null_reason
from lc_envs.registration import PLANTS, plant_id

__all__ = ["PHASE_METRICS", "TABLE_METRICS", "evaluate_expectations", "legend", "phase_table", "stats", "summarize",
           "summary_table"]

BOOTSTRAP_RESAMPLES = 2000
CONFIDENCE = 0.95

TABLE_METRICS = ("cycle_reached", "energy_rmse", "H_final_mean", "constraint_rmse", "orbit_error", "period", "amplitude",
                 "floquet_max", "contraction_rate", "convergence_time", "motor_work_pos", "motor_power_final", "peak_torque")
PHASE_METRICS = ("energy_rmse", "H_final_mean", "constraint_rmse", "orbit_error", "motor_power_final")


def stats(values: Sequence[Any]) -> dict[str, Any]:
    """mean, std (ddof=1), 95 % bootstrap CI of the mean, and n of the non-null values."""
    finite = np.array([float(v) for v in values if v is not None], dtype=float)
    if finite.size == 0:
        return {"mean": None, "std": None, "ci_low": None, "ci_high": None, "n": 0}
    mean = float(finite.mean())
    if finite.size == 1:
        return {"mean": mean, "std": 0.0, "ci_low": mean, "ci_high": mean, "n": 1}
    rng = np.random.default_rng(0)
    means = finite[rng.integers(0, finite.size, size=(BOOTSTRAP_RESAMPLES, finite.size))].mean(axis=1)
    lo, hi = np.quantile(means, [(1 - CONFIDENCE) / 2, (1 + CONFIDENCE) / 2])
    return {"mean": mean, "std": float(finite.std(ddof=1)), "ci_low": float(lo), "ci_high": float(hi),
            "n": int(finite.size)}


def summarize(records: Sequence[dict[str, Any]], case_order: Sequence[str] | None = None) -> dict[str, dict[str, Any]]:
    """Per case: env, controller, episodes, seeds and the statistics of each scalar and per-phase metric."""
    by_case: dict[str, list[dict[str, Any]]] = {}
    for rec in sorted(records, key=lambda r: r["seed"]):
        by_case.setdefault(rec["case"], []).append(rec)
    names = [c for c in (case_order or []) if c in by_case] + [c for c in by_case if c not in (case_order or [])]
    summary = {}
    for case in names:
        recs = by_case[case]
        metrics = {name: stats([r["metrics"].get(name) for r in recs]) for name in METRIC_NAMES}
        finished = [r for r in recs if not r["metrics"].get("diverged")]  # a diverged episode has no phases
        n_phases = min((len(r["metrics"].get("phases", [])) for r in finished), default=0)
        phases = []
        for k in range(n_phases):
            entries = [r["metrics"]["phases"][k] for r in finished]
            phases.append({"H_d": entries[0]["H_d"], "start": entries[0]["start"], "stop": entries[0]["stop"],
                           **{m: stats([e.get(m) for e in entries]) for m in PHASE_METRICS}})
        nulls: dict[str, dict[str, int]] = {}
        for name in METRIC_NAMES:
            for r in recs:
                reason = null_reason(name, r["metrics"])
                if reason is not None and not r["metrics"].get("diverged"):  # diverged: counted on their own
                    nulls.setdefault(name, {}).setdefault(reason, 0)
                    nulls[name][reason] += 1
        summary[case] = {
            "env": recs[0]["env"], "controller": recs[0]["controller"], "episodes": len(recs),
            "nulls": nulls,
            "seeds": [r["seed"] for r in recs], "diverged": sum(bool(r["metrics"].get("diverged")) for r in recs),
            "env_kwargs": recs[0].get("env_kwargs", {}), "controller_kwargs": recs[0].get("controller_kwargs", {}),
            "metrics": metrics, "phases": phases,
        }
    return summary


def fmt(stat: dict[str, Any], ci: bool = True) -> str:
    """'mean ± std [ci_low, ci_high]' (the spread only with several episodes)."""
    if stat["mean"] is None:
        return "–"
    text = f"{stat['mean']:.4g}"
    if stat["n"] > 1:
        text += f" ± {stat['std']:.2g}"
        if ci:
            text += f" [{stat['ci_low']:.3g}, {stat['ci_high']:.3g}]"
    return text


def header(metric: str) -> str:
    """A metric's column header with its unit, e.g. ``energy_rmse [J]`` (none for pure numbers)."""
    unit = METRIC_UNITS.get(metric, "–")
    return metric if unit == "–" else f"{metric} [{unit}]"


def summary_table(summary: dict[str, dict[str, Any]], metrics: Sequence[str] = TABLE_METRICS, ci: bool = True) -> str:
    """Markdown table: one row per case, mean ± std [95 % CI] over the seeds that did not
    diverge, and the number that did."""
    lines = ["| case | controller | episodes | diverged | " + " | ".join(map(header, metrics)) + " |",
             "|" + "---|" * (4 + len(metrics))]
    for case, s in summary.items():
        cells = [fmt(s["metrics"][m], ci) for m in metrics]
        lines.append(f"| {case} | {s['controller']} | {s['episodes']} | {s['diverged']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def legend(summary: dict[str, dict[str, Any]], metrics: Sequence[str] = TABLE_METRICS) -> str:
    """What the table's columns mean, the units of x on each plant, and why each null ("–") is null."""
    lines = ["Columns (a diverged episode has no metrics; it counts in *diverged*):", "",
             *(f"- {m}: {METRIC_DEFINITIONS[m]}" for m in metrics if m in METRIC_DEFINITIONS), ""]
    units = {}
    for s in summary.values():
        try:
            units[s["env"]] = PLANTS[plant_id(s["env"])].constraint_unit
        except ValueError:  # a plant not declared in this process
            continue
    if units:
        lines.append("Units of x: " + "; ".join(f"{unit} on {env}" for env, unit in units.items()) + ".")
    nulls = [f"- {case}, {m}: " + "; ".join(f"{reason} ({n} of {s['episodes']})" for reason, n in s["nulls"][m].items())
             for case, s in summary.items() for m in metrics if m in s.get("nulls", {})]
    if nulls:
        lines += ["", "Why a value is null (–):", "", *nulls]
    return "\n".join(lines)


def phase_table(summary: dict[str, dict[str, Any]], ci: bool = True) -> str:
    """Markdown table of the per-phase metrics, or '' with a single phase everywhere."""
    rows = [(case, p) for case, s in summary.items() for p in s["phases"]]
    if not any(len(s["phases"]) > 1 for s in summary.values()):
        return ""
    lines = ["| case | H_d [J] | segment [s] | " + " | ".join(map(header, PHASE_METRICS)) + " |",
             "|---|---|---|" + "---|" * len(PHASE_METRICS)]
    lines += [f"| {case} | {p['H_d']:g} | {p['start']:g}–{p['stop']:g} | " + " | ".join(fmt(p[m], ci) for m in PHASE_METRICS)
              + " |" for case, p in rows]
    return "\n".join(lines)


def evaluate_expectations(expectations, summary: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """A scenario's expectations with their outcome (not evaluated where a case or value is missing)."""
    out = []
    for expectation in expectations:
        try:
            passed, measured = expectation.evaluate(summary)
        except (KeyError, TypeError, IndexError) as err:
            out.append({"check": expectation.description, "passed": None, "measured": f"not evaluated ({err!r})"})
            continue
        out.append({"check": expectation.description, "passed": passed, "measured": measured})
    return out
