"""Cost of one environment step against the raw physics it wraps, as ratios.

    python benchmarks/bench_step.py [--seconds 3]

For each plant: ``mujoco.mj_step`` on the same model advancing one control period
(``frame_skip`` physics steps: the raw physics of a control tick), the unwrapped
``env.step``, and ``env.step`` through ``gym.make`` with Gymnasium's wrappers but the
``TimeLimit`` (:func:`lc_envs.registration.make_env`), all with a zero action, in µs per
control tick and as multiples of the raw physics. The difference between the unwrapped step
and the raw physics is the task layer (energy, constraint, nullspace velocity for ``info``
and the reward) and the Python step loop. The ratios are what to compare across machines.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import mujoco
import numpy as np

from lc_envs import PLANT_IDS
from lc_envs.registration import make_env


def per_call(fns: dict[str, Callable[[], object]], seconds: float, block: int = 200) -> dict[str, float]:
    """Median µs per call of each function over blocks of ``block`` calls, the functions taking
    turns block by block for about ``seconds`` (so that a change of the machine's speed during
    the run affects all of them alike)."""
    times: dict[str, list[float]] = {name: [] for name in fns}
    deadline = time.perf_counter() + seconds
    while time.perf_counter() < deadline or len(times[next(iter(fns))]) < 5:
        for name, fn in fns.items():
            start = time.perf_counter()
            for _ in range(block):
                fn()
            times[name].append((time.perf_counter() - start) / block)
    return {name: 1e6 * float(np.median(t)) for name, t in times.items()}


def bench(env_id: str, seconds: float) -> dict[str, float]:
    """µs per control tick of the raw physics, the unwrapped step and the wrapped step."""
    wrapped = make_env(env_id, episode_seconds=1e9)
    wrapped.reset(seed=0)
    env = wrapped.unwrapped
    zero = np.zeros(env.action_space.shape)
    model, data = env.model, mujoco.MjData(env.model)
    data.qpos[:] = env.data.qpos
    out = per_call({"raw physics": lambda: mujoco.mj_step(model, data, nstep=env.frame_skip),
                    "env.step": lambda: env.step(zero), "gym.make step": lambda: wrapped.step(zero)}, seconds)
    return {**out, "frame_skip": env.frame_skip}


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
