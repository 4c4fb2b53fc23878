"""Cost of one closed-loop control tick of each analytic controller, against the raw physics.

    python benchmarks/bench_controllers.py [--steps 5000] [--profile NAME] [--robots]

Runs each controller in closed loop from the paper start (unwrapped environment) and times,
per control tick, ``controller.act(obs)`` and ``env.step(u)`` separately (median over 5
blocks), and in the same run the raw physics of a control tick (``mujoco.mj_step`` x
``frame_skip`` on the same model). The table gives µs and the ratios to the raw physics:
those are what to compare across machines. ``--profile NAME`` prints where the time of that
controller's ``act`` goes (cProfile, top functions by own time). ``--robots`` measures the
catalogue robots instead (``friction-lc`` on ``lc_envs/Arm-v0``, ``elastic-lc`` on
``lc_envs/ElasticJointArm-v0``; needs the ``[robots]`` extra).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

import mujoco
import numpy as np

from baselines import controller_names, make_controller
from baselines.registry import ADAPTATION_SUFFIX
from lc_envs import PLANT_IDS
from lc_envs.plants import ARM, ELASTIC_JOINT_ARM
from lc_envs.registration import make_env
from lc_envs.robots import CATALOGUE

BLOCKS = 10


def bench(env_id: str, name: str, steps: int, options: dict | None = None, **env_kwargs) -> tuple[float, float, float]:
    """(µs of the raw physics, of act, of env.step) per control tick, measured in turns.

    Blocks of closed-loop ticks alternate with blocks of raw ``mj_step`` x frame_skip on a
    copy of the plant's data, so that the ratios hold however the machine's speed drifts.
    """
    env = make_env(env_id, episode_seconds=1e9, **env_kwargs).unwrapped
    ctrl = make_controller(name, env, **(options or {}))
    obs, _ = env.reset(seed=0)
    ctrl.reset(obs)
    raw_data = mujoco.MjData(env.model)
    raw_data.qpos[:] = env.data.qpos
    block = steps // BLOCKS
    raw, act, step = [], [], []
    for _ in range(BLOCKS):
        start = time.perf_counter()
        for _ in range(block):
            mujoco.mj_step(env.model, raw_data, nstep=env.frame_skip)
        raw.append((time.perf_counter() - start) / block)
        t_act = t_step = 0.0
        for _ in range(block):
            t0 = time.perf_counter()
            u = ctrl.act(obs)
            t1 = time.perf_counter()
            obs, *_ = env.step(u)
            t_step += time.perf_counter() - t1
            t_act += t1 - t0
        act.append(t_act / block)
        step.append(t_step / block)
    return tuple(1e6 * float(np.median(x)) for x in (raw, act, step))


def profile(env_id: str, name: str, steps: int) -> None:
    env = make_env(env_id, episode_seconds=1e9).unwrapped
    ctrl = make_controller(name, env)
    obs, _ = env.reset(seed=0)
    ctrl.reset(obs)
    prof = cProfile.Profile()
    for _ in range(steps):
        prof.enable()
        u = ctrl.act(obs)
        prof.disable()
        obs, *_ = env.step(u)
    pstats.Stats(prof).sort_stats("tottime").print_stats(20)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000, help="control ticks per measurement")
    parser.add_argument("--profile", help="controller name to profile")
    parser.add_argument("--robots", action="store_true", help="the catalogue robots instead of the papers' plants")
    args = parser.parse_args(argv)
    if args.profile:
        base = args.profile.removesuffix(ADAPTATION_SUFFIX)
        env_id = next(e for e in PLANT_IDS if base in controller_names(e))
        profile(env_id, args.profile, args.steps)
        return
    print("| env | controller | raw physics [µs] | env.step [µs] | act [µs] | closed loop [µs] | "
          "env.step / raw | act / raw | closed loop / raw |")
    print("|---|---|---|---|---|---|---|---|---|")
    if args.robots:
        rows = [(env_id, name, {}, {"robot": robot}, f"{env_id} ({robot})")
                for robot in CATALOGUE for env_id, name in ((ARM, "friction-lc"), (ELASTIC_JOINT_ARM, "elastic-lc"))]
    else:
        rows = [(env_id, n + suffix, {}, {}, env_id)
                for env_id in PLANT_IDS for n in controller_names(env_id) for suffix in ("", ADAPTATION_SUFFIX)]
        # the elastic controllers' adaptation without the drive's identification (its default with it)
        rows += [(env_id, n + ADAPTATION_SUFFIX, {"identify_drive": False}, {}, env_id)
                 for env_id in PLANT_IDS for n in controller_names(env_id) if n in ("elastic-lc", "cascaded")]
    for env_id, name, options, kwargs, label in rows:
        raw, act, step = bench(env_id, name, args.steps, options, **kwargs)
        name += " (links only)" if options else ""
        print(f"| {label} | {name} | {raw:.1f} | {step:.1f} | {act:.1f} | {act + step:.1f} | "
              f"{step / raw:.2f} | {act / raw:.2f} | {(act + step) / raw:.2f} |")


if __name__ == "__main__":
    main()
