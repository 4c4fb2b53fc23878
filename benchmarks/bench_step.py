"""Environment steps per second with a zero action, next to raw MuJoCo stepping.

    python benchmarks/bench_step.py [--seconds 3]

For each environment: ``env.step`` through ``gym.make`` (with Gymnasium's wrappers), the
unwrapped ``env.step``, and ``mujoco.mj_step`` on the same model advancing the same
simulated time (``frame_skip`` physics steps per control step). The difference between
the last two is the cost of the task layer (energy, constraint, nullspace velocity for
``info`` and the reward) and of the Python step loop.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

import lc_envs  # noqa: F401


def _rate(fn, seconds: float) -> float:
    n, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        for _ in range(200):
            fn()
        n += 200
    return n / elapsed


def bench(env_id: str, seconds: float) -> dict[str, float]:
    wrapped = gym.make(env_id, episode_seconds=1e6)
    wrapped.reset(seed=0)
    env = wrapped.unwrapped
    zero = np.zeros(env.action_space.shape)
    rates = {
        "gym.make step": _rate(lambda: wrapped.step(zero), seconds),
        "unwrapped step": _rate(lambda: env.step(zero), seconds),
    }
    model, data = env.model, mujoco.MjData(env.model)
    rates["mj_step x frame_skip"] = _rate(lambda: mujoco.mj_step(model, data, nstep=env.frame_skip), seconds)
    rates["frame_skip"] = env.frame_skip
    return rates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="time per measurement [s]")
    args = parser.parse_args()
    cols = ["gym.make step", "unwrapped step", "mj_step x frame_skip"]
    print(f"| env | frame_skip | {' | '.join(c + ' [1/s]' for c in cols)} | task layer [us/step] |")
    print("|---|---|" + "---|" * (len(cols) + 1))
    for env_id in ("lc_envs/ElasticArm-v0", "lc_envs/FrictionArm-v0"):
        r = bench(env_id, args.seconds)
        overhead = 1e6 / r["unwrapped step"] - 1e6 / r["mj_step x frame_skip"]
        print(f"| {env_id} | {r['frame_skip']} | " + " | ".join(f"{r[c]:,.0f}" for c in cols) + f" | {overhead:.0f} |")


if __name__ == "__main__":
    main()
