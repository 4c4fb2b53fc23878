"""Many arms at once: the cost per arm of a step and of the closed loop against the number of
environments N, as ratios to the raw physics per arm, and the residual environments' agent
steps per second against N.

    python benchmarks/bench_vector.py [--ticks 3000] [--sizes 1 4 16 64]

Today's way to run N arms: ``gym.make_vec(id, num_envs=N, vectorization_mode="sync")``
(Gymnasium's ``SyncVectorEnv``, one environment after the other) and a controller's
``predict`` on the batch of observations (one controller state per environment, acting one
after the other, :meth:`baselines.policy.AnalyticController.predict`). Per plant and N:

- the raw physics of a control tick for one arm (``mujoco.mj_step`` × frame_skip on a copy
  of the first environment's data), measured in blocks that alternate with the others;
- ``env.step`` of the vector environment with zero torques, per arm;
- the closed loop, the plant's analytic controller (``predict``) and the vector step, per arm;

and for each residual environment the agent steps per second of all N together with the
zero residual (each agent step runs its base controller for 10 control ticks), and their
ratio to the first N given. About ``--ticks`` arm-ticks per measurement and N. The ratios are what to
compare across machines; with every arm paying its own Python overhead, the cost per arm
does not fall with N.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

import lc_envs  # noqa: F401  (registers the ids)
from baselines import make_controller
from lc_envs import PLANT_IDS
from lc_envs.registration import PLANTS, plant_id

BLOCKS = 5
#: the controller timed in closed loop on each plant
CLOSED_LOOP = {"lc_envs/ElasticArm-v0": "elastic-lc", "lc_envs/FrictionArm-v0": "friction-lc"}
RESIDUAL_IDS = ("lc_envs/ElasticArmResidual-v0", "lc_envs/FrictionArmResidual-v0")


def _vector(env_id: str, n: int) -> gym.vector.VectorEnv:
    # the ids' own episodes (20 s, 30 s; 1000 agent steps) outlast a measurement's arm-ticks at
    # the default --ticks; a longer run autoresets, as Gymnasium's vector environments do
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="sync")


def bench_plant(env_id: str, n: int, ticks: int) -> tuple[float, float, float]:
    """(µs of the raw physics per arm, of the vector step per arm, of the closed loop per arm)
    per control tick, measured in alternating blocks."""
    envs = _vector(env_id, n)
    obs, _ = envs.reset(seed=0)
    first = envs.envs[0].unwrapped
    ctrl = make_controller(CLOSED_LOOP[env_id], envs.envs[0])
    starts = np.ones(n, dtype=bool)
    ctrl.predict(obs, episode_start=starts)
    zero = np.zeros(envs.action_space.shape)
    raw_data = mujoco.MjData(first.model)
    raw_data.qpos[:] = first.data.qpos
    block = max(2, ticks // (BLOCKS * n))
    raw, step, loop = [], [], []
    for _ in range(BLOCKS):
        start = time.perf_counter()
        for _ in range(block * n):
            mujoco.mj_step(first.model, raw_data, nstep=first.frame_skip)
        raw.append((time.perf_counter() - start) / (block * n))
        start = time.perf_counter()
        for _ in range(block):
            envs.step(zero)
        step.append((time.perf_counter() - start) / (block * n))
        obs, _ = envs.reset(seed=1)
        ctrl.predict(obs, episode_start=starts)
        start = time.perf_counter()
        for _ in range(block):
            actions, _ = ctrl.predict(obs)
            obs, *_ = envs.step(actions)
        loop.append((time.perf_counter() - start) / (block * n))
    envs.close()
    return tuple(1e6 * float(np.median(x)) for x in (raw, step, loop))


def bench_residual(env_id: str, n: int, ticks: int) -> float:
    """Agent steps per second of N residual environments together, the zero residual."""
    envs = _vector(env_id, n)
    envs.reset(seed=0)
    zero = np.zeros(envs.action_space.shape)
    steps = max(2, ticks // (10 * n))
    rates = []
    for _ in range(BLOCKS):
        start = time.perf_counter()
        for _ in range(steps):
            envs.step(zero)
        rates.append(steps * n / (time.perf_counter() - start))
    envs.close()
    return float(np.median(rates))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=3000, help="arm-ticks per measurement")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 4, 16, 64], help="numbers of environments N")
    args = parser.parse_args(argv)
    if min(args.sizes) < 1 or args.ticks < 1:
        parser.error("--sizes and --ticks must be positive integers")
    print("| env | controller | N | raw physics per arm [µs] | env.step per arm / raw | closed loop per arm / raw |")
    print("|---|---|---|---|---|---|")
    for env_id in PLANT_IDS:
        for n in args.sizes:
            raw, step, loop = bench_plant(env_id, n, args.ticks)
            print(f"| {env_id} | {CLOSED_LOOP[env_id]} | {n} | {raw:.1f} | {step / raw:.2f} | {loop / raw:.2f} |")
    print()
    print(f"| residual env | base | N | agent steps/s | / N = {args.sizes[0]} |")
    print("|---|---|---|---|---|")
    for env_id in RESIDUAL_IDS:
        base = PLANTS[plant_id(env_id)].residual_base
        first = None
        for n in args.sizes:
            rate = bench_residual(env_id, n, args.ticks)
            first = first or rate
            print(f"| {env_id} | {base} | {n} | {rate:.0f} | {rate / first:.2f} |")


if __name__ == "__main__":
    main()
