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

__all__ = ["slug", "plot_episode", "plot_energy_comparison", "plot_kinetic_energy_split", "plot_sweep"]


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
    axes[2].legend(loc="upper right", ncol=min(6, traj.q.shape[1]), fontsize="small")
    for i in range(traj.u.shape[1]):
        axes[3].plot(t, traj.u[:, i], label=f"u{i + 1}")
    axes[3].set_ylabel("torque [N m]")
    axes[3].set_xlabel("time [s]")
    axes[3].legend(loc="upper right", ncol=min(6, traj.u.shape[1]), fontsize="small")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_energy_comparison(trajs: Sequence[tuple[str, Trajectory]], path: Path, title: str = "energy") -> Path:
    """H of several cases in one figure, each with its H_d (dashed)."""
    fig, axes = plt.subplots(len(trajs), 1, figsize=(8, 2.2 * len(trajs) + 0.8), sharex=True, squeeze=False)
    for ax, (name, traj) in zip(axes[:, 0], trajs, strict=True):
        ax.plot(traj.t, traj.H, label="H")
        ax.plot(traj.t, traj.H_d, "k--", label="H_d")
        ax.set_ylabel("H [J]")
        ax.set_title(name, fontsize="medium")
    axes[0, 0].legend(loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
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
