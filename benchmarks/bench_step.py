"""Cost of one environment step against the raw physics it wraps, as ratios.

    python benchmarks/bench_step.py [--seconds 3] [--markdown]

For each plant: ``mujoco.mj_step`` on the same model advancing one control period
(``frame_skip`` physics steps: the raw physics of a control tick), the unwrapped
``env.step``, and ``env.step`` through ``gym.make`` (with Gymnasium's wrappers), all with a
zero action, in µs per control tick and as multiples of the raw physics. The difference
between the unwrapped step and the raw physics is the task layer (energy, constraint,
nullspace velocity for ``info`` and the reward) and the Python step loop. The ratios are
what to compare across machines.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

from lc_envs import PLANT_IDS


def per_call(fn, seconds: float, block: int = 200) -> float:
    """Median µs per call of ``fn`` over blocks of ``block`` calls for about ``seconds``."""
    times = []
    deadline = time.perf_counter() + seconds
    while time.perf_counter() < deadline or len(times) < 3:
        start = time.perf_counter()
        for _ in range(block):
            fn()
        times.append((time.perf_counter() - start) / block)
    return 1e6 * float(np.median(times))


def bench(env_id: str, seconds: float) -> dict[str, float]:
    """µs per control tick of the raw physics, the unwrapped step and the wrapped step."""
    wrapped = gym.make(env_id, episode_seconds=1e9)
    wrapped.reset(seed=0)
    env = wrapped.unwrapped
    zero = np.zeros(env.action_space.shape)
    model, data = env.model, mujoco.MjData(env.model)
    data.qpos[:] = env.data.qpos
    return {
        "raw physics": per_call(lambda: mujoco.mj_step(model, data, nstep=env.frame_skip), seconds),
        "env.step": per_call(lambda: env.step(zero), seconds),
        "gym.make step": per_call(lambda: wrapped.step(zero), seconds),
        "frame_skip": env.frame_skip,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="time per measurement [s]")
    args = parser.parse_args(argv)
    print("| env | frame_skip | raw physics [µs] | env.step [µs] | gym.make step [µs] | env.step / raw | "
          "gym.make step / raw |")
    print("|---|---|---|---|---|---|---|")
    for env_id in PLANT_IDS:
        r = bench(env_id, args.seconds)
        raw = r["raw physics"]
        print(f"| {env_id} | {r['frame_skip']} | {raw:.1f} | {r['env.step']:.1f} | {r['gym.make step']:.1f} | "
              f"{r['env.step'] / raw:.2f} | {r['gym.make step'] / raw:.2f} |")


if __name__ == "__main__":
    main()
