"""The README's concepts figure: friction-lc on FrictionArm from the paper start.

Left: the shoulder and elbow angles (q1, q4) against the submanifold x(q) = 0 (here the line
q4 − q_d,4 = 5 (q1 − q_d,1)): the arm starts off it, is driven onto it, and swings along it.
Middle: the constraint coordinates ‖x‖ driven towards 0 (friction-lc leaves about 1e-3 rad here:
docs/paper-f.md). Right: the energy H rising to H_d.

    python docs/concepts_figure.py      # writes docs/figures/concepts.png
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import lc_envs  # noqa: E402, F401
from baselines import make_controller  # noqa: E402

SECONDS = 8.0


def main() -> Path:
    env = gym.make("lc_envs/FrictionArm-v0", episode_seconds=SECONDS)
    ctrl = make_controller("friction-lc", env, projection=True)
    obs, info = env.reset(seed=0)
    ctrl.reset(obs)
    rows = [(info["time"], *obs[[0, 3]], info["H"], np.linalg.norm(info["x"]))]
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(ctrl.act(obs))
        rows.append((info["time"], *obs[[0, 3]], info["H"], np.linalg.norm(info["x"])))
        done = terminated or truncated
    t, q1, q4, h, x = np.array(rows).T
    q_d = env.unwrapped.config.q_d
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4), constrained_layout=True)
    line = np.linspace(q1.min() - 0.02, q1.max() + 0.02, 2)
    axes[0].plot(line, q_d[3] + 5.0 * (line - q_d[0]), "k--", lw=1, label="submanifold x(q) = 0")
    axes[0].plot(q1, q4, lw=0.8, label="the arm")
    axes[0].plot(q1[0], q4[0], "o", label="start")
    axes[0].set(xlabel="shoulder q1 [rad]", ylabel="elbow q4 [rad]", title="onto the submanifold, then along it")
    axes[0].legend(fontsize=8)
    axes[1].semilogy(t, np.maximum(x, 1e-6))
    axes[1].set(xlabel="t [s]", ylabel="‖x‖ [rad]", title="constraint coordinates driven towards 0")
    axes[2].plot(t, h, label="H")
    axes[2].axhline(env.unwrapped.task.schedule(0.0), color="k", ls="--", lw=1, label="H_d")
    axes[2].set(xlabel="t [s]", ylabel="energy [J]", title="energy regulated to H_d: the limit cycle")
    axes[2].legend(fontsize=8)
    path = Path(__file__).resolve().parent / "figures" / "concepts.png"
    fig.savefig(path, dpi=110)
    return path


if __name__ == "__main__":
    print(main())
