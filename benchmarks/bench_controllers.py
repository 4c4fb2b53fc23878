"""Cost of one control step of each analytic controller, next to the bare environment step.

    python benchmarks/bench_controllers.py [--steps 3000] [--profile NAME]

Runs each controller in closed loop from the paper start and times ``controller.act(obs)``
and ``env.step(u)`` separately (unwrapped env, µs per call, median of 5 blocks).
``--profile NAME`` prints where the time of that controller's ``act`` goes (cProfile,
top functions by own time).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

import gymnasium as gym
import numpy as np

import lc_envs  # noqa: F401
from baselines import controller_names, make_controller

ENVS = ("lc_envs/ElasticArm-v0", "lc_envs/FrictionArm-v0")


def bench(env_id: str, name: str, steps: int) -> tuple[float, float]:
    env = gym.make(env_id, episode_seconds=1e6).unwrapped
    ctrl = make_controller(name, env)
    obs, _ = env.reset(seed=0)
    ctrl.reset(obs)
    act_blocks, step_blocks = [], []
    for _ in range(5):
        t_act = t_step = 0.0
        for _ in range(steps // 5):
            t0 = time.perf_counter()
            u = ctrl.act(obs)
            t1 = time.perf_counter()
            obs, *_ = env.step(u)
            t_step += time.perf_counter() - t1
            t_act += t1 - t0
        act_blocks.append(t_act / (steps // 5))
        step_blocks.append(t_step / (steps // 5))
    return 1e6 * float(np.median(act_blocks)), 1e6 * float(np.median(step_blocks))


def profile(env_id: str, name: str, steps: int) -> None:
    env = gym.make(env_id, episode_seconds=1e6).unwrapped
    ctrl = make_controller(name, env)
    obs, _ = env.reset(seed=0)
    ctrl.reset(obs)
    prof = cProfile.Profile()
    for _ in range(steps):
        prof.enable()
        u = ctrl.act(obs)
        prof.disable()
        obs, *_ = env.step(u)
    pstats.Stats(prof).sort_stats("tottime").print_stats(15)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--profile", help="controller name to profile")
    args = parser.parse_args()
    if args.profile:
        env_id = next(e for e in ENVS if args.profile in controller_names(e))
        profile(env_id, args.profile, args.steps)
        return
    print("| env | controller | act [µs] | env.step [µs] | closed loop [steps/s] |")
    print("|---|---|---|---|---|")
    for env_id in ENVS:
        for name in controller_names(env_id):
            act, step = bench(env_id, name, args.steps)
            print(f"| {env_id} | {name} | {act:.0f} | {step:.0f} | {1e6 / (act + step):,.0f} |")


if __name__ == "__main__":
    main()
