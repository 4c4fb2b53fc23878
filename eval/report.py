"""After a run: the summary files, the expectations and the plots."""

from __future__ import annotations

from pathlib import Path

from eval.plots import plot_energy_comparison, plot_episode, plot_kinetic_energy_split, plot_sweep, slug
from eval.runner import EpisodeResult, evaluate_checks, summarize, write_summary
from eval.scenarios import Scenario

__all__ = ["finish_run"]


def finish_run(scenario: Scenario, results: list[EpisodeResult], out_dir: Path, plots: bool = True) -> str:
    """Write summary.json/summary.md (and the plots); return the markdown summary."""
    summary = summarize([r.record for r in results])
    checks = evaluate_checks(scenario, summary)
    text = write_summary(out_dir, summary, checks, title=f"lc-eval: {scenario.name}", description=scenario.description)
    if plots:
        write_plots(scenario, results, summary, out_dir)
    return text


def write_plots(scenario: Scenario, results: list[EpisodeResult], summary: dict, out_dir: Path) -> None:
    plot_dir = out_dir / "plots"
    plot_dir.mkdir(parents=True, exist_ok=True)
    first = {}
    for r in results:  # the first seed of each case
        first.setdefault(r.case.name, r)
    for name, r in first.items():
        plot_episode(r.trajectory, f"{name} ({r.case.controller}, seed {r.seed})", plot_dir / f"{slug(name)}.png")
    if scenario.sweep is None:
        trajs = [(name, r.trajectory) for name, r in first.items()]
        plot_energy_comparison(trajs, plot_dir / "energy.png", title=scenario.name)
        # Paper E Figs. 7-8: the kinetic-energy split of the elastic design
        elastic = [(n, t) for (n, t), r in zip(trajs, first.values()) if r.case.controller == "elastic-lc"]
        if elastic:
            plot_kinetic_energy_split(elastic, plot_dir / "kinetic_energy.png")
        return
    for metric in scenario.sweep.metrics:
        points: dict[str, list[tuple[float, float, float]]] = {}
        for r in first.values():
            stat = summary[r.case.name]["metrics"][metric]
            if stat["mean"] is not None:
                points.setdefault(r.case.label, []).append((r.case.sweep_value, stat["mean"], stat["std"] or 0.0))
        plot_sweep(points, scenario.sweep.parameter, metric, plot_dir / f"sweep_{metric}.png")
