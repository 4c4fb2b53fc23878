"""Many arms at once: the cost per arm of a step and of the closed loop against the number of
environments N, as ratios to the raw physics per arm, and the residual environments' agent
steps per second against N.

    python benchmarks/bench_vector.py [--ticks 3000] [--sizes 1 4 16 64]

Today's way to run N arms: ``gym.make_vec(id, num_envs=N, vectorization_mode="sync")``
(Gymnasium's ``SyncVectorEnv``, one environment after the other) and a controller's
``predict`` on the batch of observations (one controller state per environment, acting one
after the other, :meth:`baselines.policy.AnalyticController.predict`). Per plant and N:

- the raw physics of a control tick for one arm (``mujoco.mj_step`` × frame_skip on a copy
  of the first environment's data);
- ``env.step`` of the vector environment with zero torques, per arm;
- the closed loop, the base controller of the plant's residual environment (``predict``) and
  the vector step, per arm;

measured in blocks that take turns (``bench_step.per_call``);

and for each residual environment the agent steps per second of all N together with the
zero residual (each agent step runs its base controller for 10 control ticks), and their
ratio to the first N given. About ``--ticks`` arm-ticks per measurement and N. The ratios are what to
compare across machines; with every arm paying its own Python overhead, the cost per arm
does not fall with N.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import mujoco
import numpy as np
from bench_step import per_call

import lc_envs  # noqa: F401  (registers the ids)
from baselines import make_controller
from lc_envs import PLANT_IDS
from lc_envs.registration import PLANTS

#: timed blocks of each measurement (per_call's minimum)
BLOCKS = 5


def _vector(env_id: str, n: int) -> gym.vector.VectorEnv:
    # the ids' own episodes (20 s, 30 s; 1000 agent steps) outlast a measurement's arm-ticks at
    # the default --ticks; a longer run autoresets, as Gymnasium's vector environments do
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="sync")


def bench_plant(env_id: str, controller: str, n: int, ticks: int) -> dict[str, float]:
    """µs per arm and control tick of the raw physics, the vector step and the closed loop,
    measured in alternating blocks (:func:`bench_step.per_call`)."""
    idle, envs = _vector(env_id, n), _vector(env_id, n)  # zero torques on one, the controller on the other
    idle.reset(seed=0)
    obs, _ = envs.reset(seed=0)
    first = envs.envs[0].unwrapped
    ctrl = make_controller(controller, envs.envs[0])
    ctrl.predict(obs, episode_start=np.ones(n, dtype=bool))
    zero = np.zeros(idle.action_space.shape)
    raw_data = mujoco.MjData(first.model)
    raw_data.qpos[:] = first.data.qpos
    state = [obs]

    def closed_loop() -> None:
        actions, _ = ctrl.predict(state[0])
        state[0] = envs.step(actions)[0]

    out = per_call({"raw": lambda: mujoco.mj_step(first.model, raw_data, nstep=first.frame_skip * n),
                    "step": lambda: idle.step(zero), "loop": closed_loop}, 0.0, max(2, ticks // (BLOCKS * n)))
    idle.close()
    envs.close()
    return {name: us / n for name, us in out.items()}


def bench_residual(env_id: str, n: int, ticks: int) -> float:
    """Agent steps per second of N residual environments together, the zero residual."""
    envs = _vector(env_id, n)
    envs.reset(seed=0)
    zero = np.zeros(envs.action_space.shape)
    us = per_call({"step": lambda: envs.step(zero)}, 0.0, max(2, ticks // (10 * BLOCKS * n)))["step"]
    envs.close()
    return n / (1e-6 * us)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=3000, help="arm-ticks per measurement")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 4, 16, 64], help="numbers of environments N")
    args = parser.parse_args(argv)
    if min(args.sizes) < 1 or args.ticks < 1:
        parser.error("--sizes and --ticks must be positive integers")
    plants = [PLANTS[env_id] for env_id in PLANT_IDS]
    print("| env | controller | N | raw physics per arm [µs] | env.step per arm / raw | closed loop per arm / raw |")
    print("|---|---|---|---|---|---|")
    for plant in plants:  # the residual environments' base: each plant's own analytic controller
        for n in args.sizes:
            r = bench_plant(plant.id, plant.residual_base, n, args.ticks)
            print(f"| {plant.id} | {plant.residual_base} | {n} | {r['raw']:.1f} | {r['step'] / r['raw']:.2f} | "
                  f"{r['loop'] / r['raw']:.2f} |")
    print()
    print(f"| residual env | base | N | agent steps/s | / N = {args.sizes[0]} |")
    print("|---|---|---|---|---|")
    for plant in plants:
        first = None
        for n in args.sizes:
            rate = bench_residual(plant.residual_id, n, args.ticks)
            first = first or rate
            print(f"| {plant.residual_id} | {plant.residual_base} | {n} | {rate:.0f} | {rate / first:.2f} |")


if __name__ == "__main__":
    main()
