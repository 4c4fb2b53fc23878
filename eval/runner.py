"""Run evaluation cases, write results as they come, summarize and plot.

Output directory layout:

- ``episodes.jsonl``: one JSON object per finished episode, appended (and flushed) as soon
  as the episode ends: ``env``, ``controller``, ``case``, ``seed``, ``env_kwargs``,
  ``controller_kwargs``, ``steps``, ``wall_seconds`` and ``metrics``;
- ``summary.json`` / ``summary.md``: per case and controller, mean and std over seeds of
  every scalar metric (and of the per-phase metrics), plus the scenario's expectations;
- ``plots/``: PNG figures (per case: energy H with H_d dashed, ‖x‖, joint angles, torques;
  all cases: energy).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import lc_envs  # noqa: F401  (registers the environments)
from baselines import make_controller
from eval.metrics import METRIC_NAMES, episode_metrics
from eval.scenarios import Case, Scenario
from eval.trajectory import Trajectory, rollout

__all__ = ["EpisodeResult", "run_cases", "summarize", "write_summary"]


@dataclass
class EpisodeResult:
    case: Case
    seed: int
    record: dict[str, Any]
    trajectory: Trajectory


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.bool_,)):
        return bool(value)
    return value


def run_episode(case: Case, seed: int, progress=None) -> EpisodeResult:
    """Simulate one episode of a case and compute its metrics."""
    env = gym.make(case.env_id, **case.env_kwargs)
    try:
        controller = make_controller(case.controller, env, **case.controller_kwargs)
        traj = rollout(env, controller, seed, record_hz=case.record_hz, progress=progress)
    finally:
        env.close()
    record = {
        "env": case.env_id, "controller": case.controller, "case": case.name, "seed": seed,
        "env_kwargs": case.env_kwargs, "controller_kwargs": case.controller_kwargs,
        "steps": traj.steps, "wall_seconds": traj.wall_seconds, "metrics": episode_metrics(traj),
    }
    return EpisodeResult(case, seed, _jsonable(record), traj)


def _episode_steps(case: Case) -> int:
    env = gym.make(case.env_id, **case.env_kwargs)
    steps = int(round(env.unwrapped.config.episode_seconds / env.unwrapped.control_dt))
    env.close()
    return steps


def run_cases(cases: Sequence[Case], seeds: Sequence[int], out_dir: Path, show_progress: bool = True) -> list[EpisodeResult]:
    """Run every case for every seed; append each episode to ``out_dir/episodes.jsonl`` when done."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "episodes.jsonl"
    total = sum(_episode_steps(c) for c in cases) * len(seeds)
    results = []
    with tqdm(total=total, unit="step", unit_scale=True, disable=not show_progress, dynamic_ncols=True) as bar, \
            path.open("w", encoding="utf-8") as sink:
        for case in cases:
            for seed in seeds:
                bar.set_description(f"{case.name} seed {seed}")
                result = run_episode(case, seed, progress=bar.update)
                sink.write(json.dumps(result.record) + "\n")
                sink.flush()
                os.fsync(sink.fileno())
                results.append(result)
    return results


def _stats(values: list[Any]) -> dict[str, Any]:
    finite = [float(v) for v in values if v is not None]
    if not finite:
        return {"mean": None, "std": None, "n": 0}
    arr = np.asarray(finite)
    return {"mean": float(arr.mean()), "std": float(arr.std(ddof=1)) if len(arr) > 1 else 0.0, "n": len(arr)}


def summarize(records: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per case: controller, env, episodes and mean/std of each scalar and per-phase metric."""
    by_case: dict[str, list[dict[str, Any]]] = {}
    for rec in records:
        by_case.setdefault(rec["case"], []).append(rec)
    summary = {}
    for case, recs in by_case.items():
        metrics = {name: _stats([r["metrics"].get(name) for r in recs]) for name in METRIC_NAMES}
        n_phases = min(len(r["metrics"].get("phases", [])) for r in recs)
        phases = []
        for k in range(n_phases):
            entries = [r["metrics"]["phases"][k] for r in recs]
            phases.append({"H_d": entries[0]["H_d"], "start": entries[0]["start"], "stop": entries[0]["stop"],
                           **{m: _stats([e[m] for e in entries]) for m in PHASE_METRICS}})
        summary[case] = {
            "env": recs[0]["env"], "controller": recs[0]["controller"], "episodes": len(recs),
            "seeds": [r["seed"] for r in recs], "diverged": sum(bool(r["metrics"].get("diverged")) for r in recs),
            "metrics": metrics, "phases": phases,
        }
    return summary


def _fmt(stat: dict[str, Any]) -> str:
    if stat["mean"] is None:
        return "–"
    mean, std = stat["mean"], stat["std"]
    text = f"{mean:.4g}"
    return text + (f" ± {std:.2g}" if stat["n"] > 1 else "")


TABLE_METRICS = ("energy_rmse", "H_final_mean", "constraint_rmse", "convergence_time", "motor_work_pos",
                 "motor_power_final", "peak_torque", "torque_sq_integral")
PHASE_METRICS = ("energy_rmse", "H_final_mean", "constraint_rmse", "motor_power_final")


def summary_table(summary: dict[str, dict[str, Any]]) -> str:
    """Markdown table: one row per case, mean ± std over seeds."""
    head = "| case | controller | episodes | " + " | ".join(TABLE_METRICS) + " |"
    lines = [head, "|" + "---|" * (3 + len(TABLE_METRICS))]
    for case, s in summary.items():
        cells = [_fmt(s["metrics"][m]) for m in TABLE_METRICS]
        lines.append(f"| {case} | {s['controller']} | {s['episodes']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def evaluate_checks(scenario: Scenario | None, summary: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """The scenario's expectations with their outcome (skipped where a case is missing)."""
    out = []
    for check in (scenario.checks if scenario else ()):
        try:
            passed, measured = check.test(summary)
        except (KeyError, TypeError, IndexError) as err:
            out.append({"check": check.description, "passed": None, "measured": f"not evaluated ({err})"})
            continue
        out.append({"check": check.description, "passed": bool(passed), "measured": measured})
    return out


def write_summary(out_dir: Path, summary: dict[str, dict[str, Any]], checks: list[dict[str, Any]],
                  title: str, description: str = "") -> str:
    """Write ``summary.json`` and ``summary.md``; return the markdown."""
    (out_dir / "summary.json").write_text(json.dumps(_jsonable({"title": title, "description": description,
                                                                "cases": summary, "checks": checks}), indent=2))
    parts = [f"# {title}", "", description, "", summary_table(summary), ""]
    phase_rows = [(case, p) for case, s in summary.items() for p in s["phases"]] if any(
        len(s["phases"]) > 1 for s in summary.values()) else []
    if phase_rows:
        parts += ["Per phase (final 20 % of each constant-H_d segment):", "",
                  "| case | H_d | segment [s] | " + " | ".join(PHASE_METRICS) + " |", "|---|---|---|" + "---|" * len(PHASE_METRICS)]
        parts += [f"| {case} | {p['H_d']:g} | {p['start']:g}–{p['stop']:g} | "
                  + " | ".join(_fmt(p[m]) for m in PHASE_METRICS) + " |" for case, p in phase_rows]
        parts.append("")
    if checks:
        parts += ["| expectation | result | measured |", "|---|---|---|"]
        for c in checks:
            result = {True: "pass", False: "FAIL", None: "n/a"}[c["passed"]]
            parts.append(f"| {c['check']} | {result} | {c['measured']} |")
        parts.append("")
    text = "\n".join(parts)
    (out_dir / "summary.md").write_text(text)
    return text
