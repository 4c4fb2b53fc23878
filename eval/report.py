"""After a run (or from ``episodes.jsonl`` alone): summary files, expectations, plots, report.

Writes to the output directory:

- ``summary.json``: per case and controller, mean, std, 95 % bootstrap CI and n of every
  metric (and of the per-phase metrics), plus the scenario's expectations with outcomes;
- ``summary.md``: the same as tables;
- ``report.md``: the scenario, the exact command, versions, the tables with CIs, the
  expectations and the plots embedded, to paste into a paper or an issue;
- ``plots/``: per case (first seed) energy with H_d dashed, ‖x‖, joint angles, torques;
  all cases' energy; the kinetic-energy split of the elastic design; sweep plots; for a
  grid, the envelope maps; for a comparison of designs under conditions, one figure of bars
  per design and condition with their CIs (``designs.png``) instead of the per-case plots.
"""

from __future__ import annotations

import dataclasses
import json
import platform
import shlex
import sys
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from eval.plots import (
    plot_design_bars,
    plot_energy_comparison,
    plot_envelope_boundaries,
    plot_envelope_maps,
    plot_episode,
    plot_kinetic_energy_split,
    plot_robot,
    plot_sweep,
    slug,
)
from eval.records import jsonable, read_episodes, read_run_info, run_identity, versions
from eval.runner import EpisodeResult
from eval.scenarios import Case, Scenario, get_scenario
from eval.summary import evaluate_expectations, legend, phase_table, summarize, summary_table
from eval.trajectory import SERIES, Trajectory

__all__ = ["finish_run", "summarize_dir", "write_run_info"]


def write_run_info(out_dir: Path, scenario: Scenario, seeds: list[int], argv: list[str] | None = None) -> None:
    """``run.json``: what is being run, so that the directory can be summarized on its own."""
    out_dir.mkdir(parents=True, exist_ok=True)
    info = {
        "scenario": scenario.name, "description": scenario.description,
        "cases": [dataclasses.asdict(c) for c in scenario.cases], "seeds": seeds,
        "identity": run_identity(scenario, seeds),
        "command": shlex.join(["lc-eval", *(sys.argv[1:] if argv is None else argv)]),
        "started": datetime.now(timezone.utc).isoformat(timespec="seconds"), "host": platform.node(),
        "versions": versions(),
    }
    (out_dir / "run.json").write_text(json.dumps(jsonable(info), indent=2))


def _scenario_from_info(info: dict[str, Any], path: Path) -> Scenario:
    """The scenario a ``run.json`` describes (ValueError naming the file if it describes none)."""
    if not isinstance(info.get("scenario"), str):
        raise ValueError(f"{path} names no scenario: not a run description of lc-eval")
    try:
        return get_scenario(info["scenario"])
    except ValueError:  # an ad-hoc run: the cases are in run.json, there are no expectations
        pass
    try:
        cases = tuple(Case(**c) for c in info["cases"])
    except (KeyError, TypeError) as err:
        raise ValueError(f"{path} does not list the cases of its ad-hoc run ({err})") from None
    return Scenario(name=info["scenario"], description=info.get("description", ""), cases=cases)


def reference_table(records: list[dict], references) -> str:
    """Markdown table: each case's energy error against its reference's, start by start (the
    ratio's mean, least and largest over the starts both ran; "–" where either is null)."""
    energy = {(r["case"], r["seed"]): r["metrics"].get("energy_rmse") for r in records}
    lines = ["Energy error against the reference, start by start (ratio = case / reference; below 1: better):", "",
             "| case | reference | energy_rmse (mean) | reference's | ratio mean (min–max) | starts |",
             "|---|---|---|---|---|---|"]
    for case, reference in references:
        pairs = [(energy[key], energy.get((reference, key[1]))) for key in energy if key[0] == case]
        pairs = [(a, b) for a, b in pairs if a is not None and b]
        ratios = [a / b for a, b in pairs]
        cell = "–" if not ratios else f"{np.mean(ratios):.3g} ({min(ratios):.3g}–{max(ratios):.3g})"
        own, ref = (np.mean(x) if pairs else None for x in zip(*pairs, strict=True)) if pairs else (None, None)
        lines.append(f"| {case} | {reference} | {_g(own)} | {_g(ref)} | {cell} | {len(ratios)} |")
    return "\n".join(lines)


def _g(value) -> str:
    return "–" if value is None else f"{value:.3g}"


def load_trajectory(path: Path) -> Trajectory:
    """A trajectory saved with ``--save-trajectories`` (time series only)."""
    data = np.load(path)
    arrays = {k: data[k] for k in SERIES}
    return Trajectory(**arrays, torque_sq_integral=float("nan"), motor_work_pos=float("nan"),
                      peak_torque=float("nan"), steps=len(arrays["t"]) - 1, total_reward=float("nan"),
                      episode_seconds=float(arrays["t"][-1]),
                      truncation_reason=None, wall_seconds=float("nan"), schedule=data["schedule"].tolist())


def finish_run(scenario: Scenario, results: list[EpisodeResult], out_dir: Path, plots: bool = True,
               incomplete: str | None = None) -> str:
    """Write summary.json, summary.md, report.md and the plots; return the summary markdown.
    ``incomplete``: why the records are not the whole run (stated first in each file)."""
    records = [r.record for r in results]
    summary = summarize(records, [c.name for c in scenario.cases])
    checks = evaluate_expectations(scenario.expectations, summary)
    (out_dir / "summary.json").write_text(json.dumps(jsonable(
        {"scenario": scenario.name, "description": scenario.description, "complete": incomplete is None,
         "incomplete": incomplete, "cases": summary, "checks": checks}), indent=2))
    text = _summary_markdown(scenario, summary, checks, ci=False)
    if scenario.references:
        text += "\n" + reference_table(records, scenario.references) + "\n"
    if incomplete is not None:
        text = f"**Incomplete run**: {incomplete}\n\n{text}"
    (out_dir / "summary.md").write_text(text)
    figures = _write_plots(scenario, results, summary, out_dir) if plots else []
    _write_report(out_dir, scenario, summary, checks, figures, incomplete)
    return text


def summarize_dir(out_dir: Path, plots: bool = True) -> str:
    """Rebuild the summary files (and the plots that need no trajectories, or saved ones) from disk."""
    scenario = _scenario_from_info(read_run_info(out_dir), out_dir / "run.json")
    by_name = {c.name: c for c in scenario.cases}
    records = read_episodes(out_dir / "episodes.jsonl")
    if not records:
        raise ValueError(f"{out_dir / 'episodes.jsonl'} holds no finished episode")
    results = []
    for rec in records:
        case = by_name.get(rec["case"]) or Case(rec["case"], rec["env"], rec["controller"], rec.get("env_kwargs", {}),
                                                rec.get("controller_kwargs", {}))
        npz = out_dir / "trajectories" / f"{slug(rec['case'])}__seed{rec['seed']}.npz"
        results.append(EpisodeResult(case, rec["seed"], rec, load_trajectory(npz) if npz.exists() else None))
    return finish_run(scenario, results, out_dir, plots=plots, incomplete=_incompleteness(out_dir, scenario, records))


def _incompleteness(out_dir: Path, scenario: Scenario, records: list[dict]) -> str | None:
    """Why the records of ``out_dir`` are not its whole run (None if they are): episodes
    missing from the cases and seeds run.json names, or a run still writing."""
    from eval.records import RunLock

    seeds = read_run_info(out_dir).get("seeds") or []
    expected = len(scenario.cases) * len(seeds)
    reasons = []
    if len(records) < expected:
        reasons.append(f"{len(records)} of the {expected} episodes of run.json ({len(scenario.cases)} cases x "
                       f"{len(seeds)} seeds) are finished; complete them with lc-eval --resume")
    try:
        with RunLock(out_dir):
            pass
    except ValueError:
        reasons.append("an lc-eval is still writing to the directory")
    return "; ".join(reasons) or None


def _summary_markdown(scenario: Scenario, summary, checks, ci: bool, header: bool = True) -> str:
    parts = [f"# lc-eval: {scenario.name}", "", scenario.description, ""] if header else []
    parts += ["Mean ± std over seeds" + (" [95 % bootstrap CI]" if ci else "") + "; final window = last 20 %.", "",
             summary_table(summary, ci=ci), "", legend(summary), ""]
    if scenario.notes:
        parts += ["Notes:", "", *(f"- {note}" for note in scenario.notes), ""]

    phases = phase_table(summary, ci=ci)
    if phases:
        parts += ["Per phase (final 20 % of each constant-H_d segment):", "", phases, ""]
    if checks:
        parts += ["| expectation | result | measured |", "|---|---|---|"]
        parts += [f"| {c['check']} | {({True: 'pass', False: 'FAIL', None: 'n/a'})[c['passed']]} | {c['measured']} |"
                  for c in checks]
        parts.append("")
    return "\n".join(parts)


def _write_report(out_dir: Path, scenario: Scenario, summary, checks, figures: list[Path],
                  incomplete: str | None = None) -> None:
    info = json.loads((out_dir / "run.json").read_text()) if (out_dir / "run.json").exists() else {}
    seeds = info.get("seeds", sorted({s for v in summary.values() for s in v["seeds"]}))
    lines = [f"# lc-eval report: {scenario.name}", "", scenario.description, "",
             *([f"**Incomplete run**: {incomplete}", ""] if incomplete is not None else []),
             f"- command: `{info.get('command', 'lc-eval')}`",
             f"- started: {info.get('started', '?')} on {info.get('host', '?')}",
             f"- seeds: {seeds}",
             "- versions: " + ", ".join(f"{k} {v}" for k, v in info.get("versions", versions()).items()), "",
             "## Results", "", _summary_markdown(scenario, summary, checks, ci=True, header=False), ""]
    cases = [f"- `{name}`: {s['controller']} on {s['env']}, env {json.dumps(s['env_kwargs'])}, "
             f"controller {json.dumps(s['controller_kwargs'])}" for name, s in summary.items()]
    lines += ["## Cases", "", *cases, ""]
    if figures:
        lines += ["## Plots", ""] + [f"![{p.stem}]({p.relative_to(out_dir).as_posix()})" for p in figures] + [""]
    (out_dir / "report.md").write_text("\n".join(lines))


def _write_plots(scenario: Scenario, results: list[EpisodeResult], summary, out_dir: Path) -> list[Path]:
    plot_dir = out_dir / "plots"
    plot_dir.mkdir(parents=True, exist_ok=True)
    figures: list[Path] = []
    first: dict[str, EpisodeResult] = {}
    for r in results:  # the first seed of each case that has a trajectory
        if r.trajectory is not None and (r.case.name not in first or r.seed < first[r.case.name].seed):
            first[r.case.name] = r
    if scenario.grid is not None:
        return _grid_plots(scenario, summary, plot_dir)
    if scenario.robot_figures:
        from eval.video import render_configuration  # rendering only where a figure needs a frame

        return [plot_robot(r.trajectory, render_configuration(r.case, r.trajectory.q[-1]),
                           f"{name} ({r.case.env_id}, {r.case.controller}, seed {r.seed})", plot_dir / f"{slug(name)}.png")
                for name, r in first.items()]
    if all(c.design is not None and c.condition is not None for c in scenario.cases):
        return [_design_plot(scenario, summary, plot_dir)]
    if scenario.sweep is not None:
        for metric in scenario.sweep.metrics:
            points: dict[str, list[tuple[float, float, float, float]]] = {}
            for case in scenario.cases:
                stat = summary.get(case.name, {}).get("metrics", {}).get(metric)
                if stat and stat["mean"] is not None:
                    points.setdefault(case.label, []).append((case.sweep_value, stat["mean"], stat["ci_low"],
                                                              stat["ci_high"]))
            if points:
                figures.append(plot_sweep(points, scenario.sweep.parameter, metric, plot_dir / f"sweep_{metric}.png",
                                          log=scenario.sweep.log))
        return figures
    for name, r in first.items():
        figures.append(plot_episode(r.trajectory, f"{name} ({r.case.controller}, seed {r.seed})",
                                    plot_dir / f"{slug(name)}.png"))
    ordered = [(c.name, first[c.name].trajectory) for c in scenario.cases if c.name in first]
    if ordered:
        figures.insert(0, plot_energy_comparison(ordered, plot_dir / "energy.png", title=scenario.name))
    elastic = [(c.name, first[c.name].trajectory) for c in scenario.cases
               if c.name in first and c.controller == "elastic-lc"]
    if elastic:  # Paper E Figs. 7-8: the kinetic-energy split of the elastic design
        figures.insert(1, plot_kinetic_energy_split(elastic, plot_dir / "kinetic_energy.png"))
    return figures



#: the metrics of the design comparison figure
DESIGN_METRICS = ("energy_rmse", "constraint_rmse", "orbit_error")


def _design_plot(scenario: Scenario, summary, plot_dir: Path) -> Path:
    """A comparison of designs: per metric, bars per condition and design with their CIs."""
    designs = list(dict.fromkeys(c.design for c in scenario.cases))
    conditions = list(dict.fromkeys(c.condition for c in scenario.cases))
    stats: dict[str, dict[tuple[str, str], tuple[float, float, float]]] = {m: {} for m in DESIGN_METRICS}
    for case in scenario.cases:
        metrics = summary.get(case.name, {}).get("metrics", {})
        for metric in DESIGN_METRICS:
            stat = metrics.get(metric)
            if stat and stat["mean"] is not None:
                stats[metric][(case.design, case.condition)] = (stat["mean"], stat["ci_low"], stat["ci_high"])
    return plot_design_bars(stats, designs, conditions, plot_dir / "designs.png", scenario.name)


def _grid_plots(scenario: Scenario, summary, plot_dir: Path) -> list[Path]:
    """The envelope maps of a grid scenario and the overlay of their success boundaries."""
    grid = scenario.grid
    xs = sorted({c.grid_value[0] for c in scenario.cases})
    ys = sorted({c.grid_value[1] for c in scenario.cases})
    maps: dict[str, dict[str, np.ndarray]] = {}
    for case in scenario.cases:
        grids = maps.setdefault(case.label, {"success": np.full((len(ys), len(xs)), np.nan),
                                             "energy_error": np.full((len(ys), len(xs)), np.nan)})
        metrics = summary.get(case.name, {}).get("metrics", {})
        x, y = case.grid_value
        cell = (ys.index(y), xs.index(x))
        if metrics.get("cycle_reached", {}).get("mean") is not None:
            grids["success"][cell] = metrics["cycle_reached"]["mean"]
        if metrics.get("H_final_mean", {}).get("mean") is not None:
            grids["energy_error"][cell] = abs(metrics["H_final_mean"]["mean"] - x) / x
    return [plot_envelope_maps(maps, xs, ys, grid.x_parameter, grid.y_parameter, plot_dir / "envelope_maps.png"),
            plot_envelope_boundaries(maps, xs, ys, grid.x_parameter, grid.y_parameter,
                                     plot_dir / "envelope_boundaries.png")]
