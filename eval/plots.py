"""Matplotlib figures of recorded episodes (PNG, no display needed)."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from eval.trajectory import Trajectory  # noqa: E402

__all__ = ["plot_design_bars", "plot_energy_comparison", "plot_envelope_boundaries", "plot_envelope_maps",
           "plot_episode", "plot_kinetic_energy_split", "plot_learning_curves", "plot_robot", "plot_sweep", "slug"]


def slug(name: str) -> str:
    """A file-name-safe version of a case name."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_") or "case"


def plot_episode(traj: Trajectory, title: str, path: Path) -> Path:
    """Energy H with H_d (dashed), ‖x‖, joint angles and torques over time."""
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    t = traj.t
    axes[0].plot(t, traj.H, label="H")
    axes[0].plot(t, traj.H_d, "k--", label="H_d")
    axes[0].set_ylabel("energy [J]")
    axes[0].legend(loc="upper right")
    xnorm = np.linalg.norm(traj.x, axis=1)
    axes[1].semilogy(t, np.maximum(xnorm, 1e-12))
    axes[1].set_ylabel("‖x‖")
    for i in range(traj.q.shape[1]):
        axes[2].plot(t, traj.q[:, i], label=f"q{i + 1}")
    axes[2].set_ylabel("joint angle [rad]")
    for i in range(traj.u.shape[1]):
        axes[3].plot(t, traj.u[:, i], label=f"u{i + 1}")
    axes[3].set_ylabel("torque [N m]")
    axes[3].set_xlabel("time [s]")
    # legends beside the panels, where they hide no curve
    for ax in axes[2:]:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small", borderaxespad=0.0)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_robot(traj: Trajectory, frame: np.ndarray | None, title: str, path: Path) -> Path:
    """H with H_d, ‖x‖ over time, and a frame of the arm at the end of the episode (None: no
    frame, e.g. without an offscreen renderer)."""
    fig = plt.figure(figsize=(11, 4.2))
    grid = fig.add_gridspec(2, 2, width_ratios=(1.6, 1.0))
    energy, constraint = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[1, 0])
    energy.plot(traj.t, traj.H, label="H")
    energy.plot(traj.t, traj.H_d, "k--", label="H_d")
    energy.set_ylabel("energy [J]")
    energy.legend(loc="upper right")
    constraint.semilogy(traj.t, np.maximum(np.linalg.norm(traj.x, axis=1), 1e-12))
    constraint.set_ylabel("‖x‖")
    constraint.set_xlabel("time [s]")
    picture = fig.add_subplot(grid[:, 1])
    picture.axis("off")
    if frame is not None:
        picture.imshow(frame)
        picture.set_title(f"t = {traj.t[-1]:.1f} s", fontsize="small")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_energy_comparison(trajs: Sequence[tuple[str, Trajectory]], path: Path, title: str = "energy") -> Path:
    """H of several cases in one figure, each with its H_d (dashed); each panel spans its own
    episode (cases of different lengths share no time axis)."""
    fig, axes = plt.subplots(len(trajs), 1, figsize=(8, 2.2 * len(trajs) + 0.8), squeeze=False)
    for ax, (name, traj) in zip(axes[:, 0], trajs, strict=True):
        ax.plot(traj.t, traj.H, label="H")
        ax.plot(traj.t, traj.H_d, "k--", label="H_d")
        ax.set_ylabel("H [J]")
        ax.set_xlabel("time [s]")
        ax.set_xlim(traj.t[0], traj.t[-1])
        ax.set_title(name, fontsize="medium")
    axes[0, 0].legend(loc="upper right")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_kinetic_energy_split(trajs: Sequence[tuple[str, Trajectory]], path: Path, t_max: float = 4.0) -> Path:
    """Total kinetic energy and its constraint-space and nullspace parts over the first
    ``t_max`` seconds (Paper E Figs. 7-8)."""
    fig, axes = plt.subplots(len(trajs), 1, figsize=(8, 2.5 * len(trajs) + 0.8), sharex=True, squeeze=False)
    for ax, (name, traj) in zip(axes[:, 0], trajs, strict=True):
        k = traj.t <= t_max
        ax.plot(traj.t[k], traj.ke_constraint[k] + traj.ke_nullspace[k], "k", label="total")
        ax.plot(traj.t[k], traj.ke_constraint[k], color="0.35", label="constraint space ½ẋᵀΛxẋ")
        ax.plot(traj.t[k], traj.ke_nullspace[k], color="0.7", label="nullspace ½Λn v²")
        ax.set_ylabel("kinetic energy [J]")
        ax.set_title(name, fontsize="medium")
    axes[0, 0].legend(loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_sweep(points: dict[str, list[tuple[float, float, float, float]]], parameter: str, metric: str,
               path: Path, log: bool = False) -> Path:
    """Metric against the swept parameter, one line per group (controller) with its 95 % CI band.

    Args:
        points: per group, (parameter value, mean, ci_low, ci_high) tuples.
        log: log-log axes.
    """
    fig, ax = plt.subplots(figsize=(7, 4))
    for label, rows in points.items():
        rows = sorted(rows)
        x = np.array([r[0] for r in rows])
        mean = np.array([r[1] for r in rows], dtype=float)
        low = np.array([r[2] for r in rows], dtype=float)
        high = np.array([r[3] for r in rows], dtype=float)
        ax.plot(x, mean, "o-", label=label)
        ax.fill_between(x, low, high, alpha=0.2)
    if log:
        ax.set_xscale("log")
        ax.set_yscale("log")
    ax.set_xlabel(parameter)
    ax.set_ylabel(metric)
    ax.grid(True, alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_design_bars(stats: dict[str, dict[tuple[str, str], tuple[float, float, float]]], designs: Sequence[str],
                     conditions: Sequence[str], path: Path, title: str) -> Path:
    """One panel per metric: bars per condition, one per design, with 95 % CI whiskers (log scale).

    Args:
        stats: per metric, (design, condition) -> (mean, ci_low, ci_high); missing pairs are gaps.
        designs: the bar order within a condition.
        conditions: the x-axis order.
    """
    fig, axes = plt.subplots(len(stats), 1, figsize=(max(8.0, 1.3 * len(conditions) * len(designs) / 3), 3.0 * len(stats)),
                             squeeze=False)
    width = 0.8 / len(designs)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    x = np.arange(len(conditions))
    for ax, (metric, values) in zip(axes[:, 0], stats.items(), strict=True):
        for k, design in enumerate(designs):
            rows = [values.get((design, c), (np.nan, np.nan, np.nan)) for c in conditions]
            mean, low, high = (np.array(col, dtype=float) for col in zip(*rows, strict=True))
            err = np.vstack([np.clip(mean - low, 0, None), np.clip(high - mean, 0, None)])
            ax.bar(x + (k - (len(designs) - 1) / 2) * width, mean, width, yerr=err, capsize=2, label=design,
                   color=colors[k % len(colors)])
        ax.set_yscale("log")
        ax.set_ylabel(metric)
        ax.set_xticks(x, conditions, fontsize="small")
        ax.grid(True, axis="y", alpha=0.3, which="both")
    axes[0, 0].set_title(title)
    axes[0, 0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_learning_curves(curves: dict[str, list[dict[str, float]]], path: Path) -> Path:
    """Energy and orbit error of the periodic evaluations against the training steps, one line
    per run (the rows of each run's ``evaluations.jsonl``)."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for name, rows in curves.items():
        steps = [r["timesteps"] for r in rows]
        for ax, key in zip(axes, ("energy_rmse", "orbit_error"), strict=True):
            ax.plot(steps, [r[key] for r in rows], "o-", ms=3, label=name)
    for ax, key in zip(axes, ("energy_rmse [J]", "orbit_error [rad]"), strict=True):
        ax.set_yscale("log")
        ax.set_xlabel("agent steps")
        ax.set_ylabel(key)
        ax.grid(True, alpha=0.3, which="both")
    axes[1].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _grid_axes(ax, x_values, y_values, x_label, y_label):
    ax.set_xticks(range(len(x_values)), [f"{v:g}" for v in x_values], rotation=45)
    ax.set_yticks(range(len(y_values)), [f"{v:g}" for v in y_values])
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)


def plot_envelope_maps(maps: dict[str, dict[str, np.ndarray]], x_values: Sequence[float], y_values: Sequence[float],
                       x_label: str, y_label: str, path: Path) -> Path:
    """Per group (a row) the success fraction and the relative energy error |H_final_mean − H_d|/H_d
    on the grid (cells in the order of the values, x along the columns).

    Args:
        maps: per group, ``success`` and ``energy_error`` arrays of shape (len(y), len(x)).
    """
    fig, axes = plt.subplots(len(maps), 2, figsize=(11, 4.2 * len(maps)), squeeze=False)
    for row, (label, grid) in zip(axes, maps.items(), strict=True):
        image = row[0].imshow(grid["success"], origin="lower", vmin=0.0, vmax=1.0, cmap="RdYlGn", aspect="auto")
        for (i, j), value in np.ndenumerate(grid["success"]):
            if np.isfinite(value):
                row[0].text(j, i, f"{value:.2g}", ha="center", va="center", fontsize="x-small")
        fig.colorbar(image, ax=row[0], label="cycle reached (fraction of starts)")
        error = np.clip(grid["energy_error"], 1e-5, 10.0)
        image = row[1].imshow(np.log10(error), origin="lower", vmin=-5, vmax=1, cmap="viridis_r", aspect="auto")
        fig.colorbar(image, ax=row[1], label="log10 |H_final_mean − H_d| / H_d")
        for ax, title in zip(row, ("success", "energy error"), strict=True):
            _grid_axes(ax, x_values, y_values, x_label, y_label)
            ax.set_title(f"{label}: {title}", fontsize="medium")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_envelope_boundaries(maps: dict[str, dict[str, np.ndarray]], x_values: Sequence[float],
                             y_values: Sequence[float], x_label: str, y_label: str, path: Path) -> Path:
    """The success boundary (half of the starts reach the cycle) of every group on one grid."""
    fig, ax = plt.subplots(figsize=(7, 5))
    for k, (label, grid) in enumerate(maps.items()):
        color = f"C{k}"
        success = np.nan_to_num(grid["success"], nan=0.0)
        if success.min() < 0.5 < success.max():
            ax.contour(success, levels=[0.5], colors=[color], linewidths=2.0)
        inside = np.argwhere(success >= 0.5)
        ax.scatter(inside[:, 1] + 0.08 * (k - 1), inside[:, 0], s=18, color=color, label=f"{label} (≥ half reach it)")
    _grid_axes(ax, x_values, y_values, x_label, y_label)
    ax.set_title("where each design sustains the cycle (boundary: half of the starts)", fontsize="medium")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
