"""Run evaluation cases (serially, in a local process pool, or on Ray), writing results as they come.

Output directory layout:

- ``run.json``: what was run (scenario, cases, seeds, command, versions), written first;
- ``episodes.jsonl``: one JSON object per finished episode, appended and flushed as soon as
  the episode ends: ``env``, ``controller``, ``case``, ``seed``, ``env_kwargs``,
  ``controller_kwargs``, ``steps``, ``wall_seconds`` and ``metrics``. An interrupted run
  leaves every finished episode in it (a line cut by a kill is ignored when read back);
  ``--resume`` runs only the (case, seed) pairs it does not hold yet;
- ``trajectories/<case>__seed<k>.npz`` with ``--save-trajectories``;
- ``summary.json`` / ``summary.md`` / ``report.md`` / ``plots/`` (see :mod:`eval.report`).

Every episode depends only on its case and seed, so the results are the same whatever the
backend or the number of workers (only the order of the lines may differ).
"""

from __future__ import annotations

import json
import os
import socket
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from baselines.protocol import Policy
from eval.metrics import episode_metrics
from eval.records import EpisodeLog, jsonable, read_episodes
from eval.scenarios import Case
from eval.trajectory import Trajectory, rollout
from lc_envs.registration import import_packages, make_env

__all__ = ["EpisodeResult", "RunOptions", "case_env", "check_cases", "episode_steps", "make_policy", "run_cases"]

#: settle time before the return-map measurement [s] (capped by the episode length)
FLOQUET_SETTLE_SECONDS = 20.0


@dataclass(frozen=True)
class RunOptions:
    """How to run: backend (``serial``, ``process``, ``ray``), workers, Floquet, trajectories."""

    workers: int = 1
    backend: str = "process"
    ray_address: str | None = None
    floquet: bool = True
    save_trajectories: bool = False
    show_progress: bool = True
    #: modules every worker imports first (packages that declare plants: ``--gym-packages``)
    gym_packages: tuple[str, ...] = ()


@dataclass
class EpisodeResult:
    case: Case
    seed: int
    record: dict[str, Any]
    trajectory: Trajectory | None


def make_policy(case: Case, env) -> Policy:
    """The policy of a case: a trained one (``policy_dir``), or one of
    :func:`baselines.protocol.make_policy` by name."""
    if case.policy_dir is not None:
        from baselines.learned import LearnedPolicy

        return LearnedPolicy(case.policy_dir)
    from baselines.protocol import make_policy as policy_by_name

    return policy_by_name(case.controller, env, **case.controller_kwargs)


_ENV_CACHE_SIZE = 8
_envs: OrderedDict[str, gym.Env] = OrderedDict()


def case_env(env_id: str, env_kwargs: dict[str, Any]) -> gym.Env:
    """The environment of a case, made once per process and reused for its episodes.

    Every episode resets it with its own seed, so reuse changes no number; it keeps the
    task's reference orbits (:meth:`lc_envs.tasks.LimitCycleTask.reference_orbit`) from one
    episode to the next. The last few environments are kept.
    """
    key = json.dumps([env_id, jsonable(env_kwargs)], sort_keys=True)
    if key in _envs:
        _envs.move_to_end(key)
        return _envs[key]
    env = _envs[key] = make_env(env_id, **env_kwargs)
    while len(_envs) > _ENV_CACHE_SIZE:
        _envs.popitem(last=False)[1].close()
    return env


def check_cases(cases: Sequence[Case]) -> None:
    """Build every case's environment and policy once: bad keywords, controllers or policy
    directories raise here (ValueError, TypeError) instead of in a worker mid-run."""
    for case in cases:
        env = case_env(case.env_id, case.env_kwargs)
        make_policy(case, env).check_env(env)


def run_episode(case: Case, seed: int, floquet: dict[str, Any] | None, progress: Callable[[int], None] | None = None
                ) -> tuple[dict[str, Any], Trajectory]:
    """Simulate one episode of a case; its JSON record and trajectory."""
    env = case_env(case.env_id, case.env_kwargs)
    policy = make_policy(case, env)
    traj = rollout(env, policy, seed, record_hz=case.record_hz, progress=progress)
    task = env.unwrapped.plant.task
    orbits = {float(h): task.reference_orbit(h) for h in {h for _, h in traj.schedule}}
    record = {
        "env": case.env_id, "controller": case.controller, "case": case.name, "seed": seed,
        "design": case.design, "condition": case.condition,
        "env_kwargs": case.env_kwargs, "controller_kwargs": case.controller_kwargs,
        "steps": traj.steps, "wall_seconds": traj.wall_seconds,
        "metrics": episode_metrics(traj, orbits, floquet),
    }
    return jsonable(record), traj


def case_floquet(case: Case, seed: int) -> dict[str, Any]:
    """``floquet_max``, ``contraction_rate`` and their checks of a case at its final H_d, from a
    settled run without pushes or noise (:mod:`eval.floquet`); each is None with a reason where no
    oscillation is sustained or the estimate fails its checks."""
    from eval.floquet import closed_loop_floquet

    plant = case_env(case.env_id, case.env_kwargs).unwrapped.plant
    h_d = plant.task.schedule.values[-1]
    settle = min(plant.config.episode_seconds, FLOQUET_SETTLE_SECONDS)
    if h_d <= 0.0:
        return _no_rate("H_d = 0: an equilibrium, no cycle")
    if case.env_kwargs.get("plant_randomization"):
        return _no_rate("plant_randomization draws a new plant at every reset: a return map needs one plant")
    kwargs = {**case.env_kwargs, "H_d": h_d, "pushes": None, "obs_noise": 0.0, "episode_seconds": settle + 1e4}
    env = make_env(case.env_id, **kwargs)
    try:
        result = closed_loop_floquet(env, make_policy(case, env), settle_seconds=settle, seed=seed)
    finally:
        env.close()
    if result is None:
        return _no_rate("no oscillation sustained after settling")
    return {"floquet_max": result.floquet_max, "floquet_check": result.check,
            "contraction_rate": result.contraction, "contraction_check": result.contraction_check}


#: the metrics a case's Floquet estimate gives every one of its episodes
FLOQUET_KEYS = ("floquet_max", "floquet_check", "contraction_rate", "contraction_check")


def _no_rate(reason: str) -> dict[str, Any]:
    return {"floquet_max": None, "floquet_check": {"reason": reason},
            "contraction_rate": None, "contraction_check": {"reason": reason}}


def episode_steps(case: Case) -> int:
    """Control steps of one episode of a case."""
    return case_env(case.env_id, case.env_kwargs).unwrapped.episode_steps


def _episode_task(case: Case, seed: int, floquet: dict[str, Any] | None, save_dir: str | None, progress=None):
    if progress is None and _progress_queue is not None:  # a worker process: steps go to the main's bar
        progress = _progress_queue.put
    record, traj = run_episode(case, seed, floquet, progress)
    if save_dir is not None:
        _save_trajectory(Path(save_dir), case.name, seed, traj)
    return record, traj


def _save_trajectory(directory: Path, case: str, seed: int, traj: Trajectory) -> Path:
    from eval.plots import slug

    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{slug(case)}__seed{seed}.npz"
    np.savez_compressed(path, **traj.arrays(), schedule=np.asarray(traj.schedule, dtype=float))
    return path


#: in a worker process: the queue its episodes' step counts go to (see _init_worker)
_progress_queue = None


def _init_worker(parent: int, progress_queue, packages: tuple[str, ...] = ()) -> None:
    global _progress_queue
    _progress_queue = progress_queue
    _exit_with_parent(parent)
    import_packages(packages)


def _with_packages(packages: tuple[str, ...], fn, *args):
    """``fn(*args)`` after importing ``packages`` (a Ray worker's first task imports them)."""
    import_packages(packages)
    return fn(*args)


def _exit_with_parent(parent: int) -> None:
    """In a worker: exit as soon as the process that started it is gone (a killed lc-eval
    must not leave its workers running)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="exit-with-parent").start()


#: how long a Ray head may take to answer before --ray-address is given up [s]
RAY_CONNECT_TIMEOUT = 10.0


def _check_reachable(address: str) -> None:
    """ValueError unless the head of a Ray cluster at ``host:port`` (or ``ray://host:port``)
    accepts a connection within :data:`RAY_CONNECT_TIMEOUT` (Ray itself retries for minutes);
    ``auto`` and ``local`` are left to Ray."""
    target = address.removeprefix("ray://")
    host, _, port = target.rpartition(":")
    if not host or not port.isdigit():
        return
    try:
        with socket.create_connection((host, int(port)), timeout=RAY_CONNECT_TIMEOUT):
            pass
    except OSError as err:
        raise ValueError(f"--ray-address {address}: no Ray cluster answers there ({err}); start one with "
                         "'ray start --head' or give the address it prints") from None


class _Backend:
    """Submit callables and get their results as they complete."""

    def __init__(self, options: RunOptions):
        self.options = options
        self._pool = None
        self._ray = None
        #: where worker processes report their steps (None: no live progress from workers)
        self.progress_queue = None
        if options.backend == "ray":
            try:
                import ray
            except ImportError as err:
                raise ValueError("--backend ray needs Ray: pip install 'lc-envs[ray]'") from err
            if not ray.is_initialized():
                if options.ray_address:
                    _check_reachable(options.ray_address)
                try:
                    ray.init(address=options.ray_address, ignore_reinit_error=True, log_to_driver=False,
                             include_dashboard=False, **({} if options.ray_address else {"num_cpus": options.workers}))
                except ConnectionError as err:
                    raise ValueError(f"--ray-address {options.ray_address}: {err}") from None
            self._ray = ray
            self._remote = ray.remote(lambda fn, *args: _with_packages(options.gym_packages, fn, *args))
        elif options.backend == "process" and options.workers > 1:
            context = get_context("spawn")
            self.progress_queue = context.SimpleQueue()
            self._pool = ProcessPoolExecutor(max_workers=options.workers, mp_context=context,
                                             initializer=_init_worker,
                                             initargs=(os.getpid(), self.progress_queue, options.gym_packages))
        elif options.backend not in ("process", "serial"):
            raise ValueError(f"backend must be 'serial', 'process' or 'ray', got {options.backend!r}")

    @property
    def serial(self) -> bool:
        return self._pool is None and self._ray is None

    def map_unordered(self, fn, arg_list, progress=None):
        """Yield (args, result) as results come in (``progress`` is passed to serial calls only)."""
        if self._ray is not None:
            refs = {self._remote.remote(fn, *args): args for args in arg_list}
            pending = list(refs)
            while pending:
                done, pending = self._ray.wait(pending, num_returns=1)
                yield refs[done[0]], self._ray.get(done[0])
        elif self._pool is not None:
            futures = {self._pool.submit(fn, *args): args for args in arg_list}
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
        else:
            for args in arg_list:
                yield args, (fn(*args, progress) if progress is not None else fn(*args))

    def close(self):
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self.progress_queue.put(None)  # ends the progress thread

    def follow_progress(self, update: Callable[[int], None]) -> None:
        """Pass the steps the workers report to ``update``, from a thread, until :meth:`close`."""
        if self.progress_queue is None:
            return

        def drain() -> None:
            while (steps := self.progress_queue.get()) is not None:
                update(steps)

        threading.Thread(target=drain, daemon=True, name="worker-progress").start()


def run_cases(cases: Sequence[Case], seeds: Sequence[int], out_dir: Path, options: RunOptions = RunOptions(),
              resume: bool = False) -> list[EpisodeResult]:
    """Run every case for every seed (Floquet estimates first, once per case).

    Each finished episode is appended to ``out_dir/episodes.jsonl`` at once. With ``resume``
    the episodes already there are kept and not run again; without it, an existing
    non-empty file is an error (nothing done is overwritten).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "episodes.jsonl"
    existing = read_episodes(path)
    if existing and not resume:
        raise ValueError(f"{path} already holds {len(existing)} episodes: pass --resume to complete the run, "
                         "or choose another --out")
    by_name = {c.name: c for c in cases}
    done = {(r["case"], r["seed"]) for r in existing if r["case"] in by_name}
    results = [EpisodeResult(by_name[r["case"]], r["seed"], r, None) for r in existing if r["case"] in by_name]
    todo = [(c, s) for c in cases for s in seeds if (c.name, s) not in done]
    floquet = {r["case"]: {k: r["metrics"].get(k) for k in FLOQUET_KEYS} for r in existing}
    todo_cases = [by_name[name] for name in dict.fromkeys(c.name for c, _ in todo)]
    for c in cases:
        if not c.floquet:
            floquet[c.name] = _no_rate("the scenario estimates no return map for this case")
    needs_floquet = [c for c in todo_cases if c.name not in floquet] if options.floquet else []
    save_dir = str(out_dir / "trajectories") if options.save_trajectories else None

    backend = _Backend(options)
    steps = {c.name: episode_steps(c) for c in todo_cases}
    try:
        # the Floquet estimates first, a phase of its own: its time is not the episodes' steps
        with tqdm(total=len(needs_floquet), desc="Floquet estimates", unit="case", dynamic_ncols=True,
                  disable=not options.show_progress or not needs_floquet) as bar:
            for (case, _), value in backend.map_unordered(case_floquet, [(c, seeds[0]) for c in needs_floquet]):
                floquet[case.name] = value
                shown = {k: value[k] if value[k] is None else round(value[k], 4)
                         for k in ("floquet_max", "contraction_rate")}
                bar.set_postfix_str(f"{case.name}: {shown}")
                bar.update(1)
        with tqdm(total=sum(steps[c.name] for c, _ in todo), desc="episodes", unit="step", unit_scale=True,
                  disable=not options.show_progress, dynamic_ncols=True) as bar, EpisodeLog(path, existing) as log:
            args = [(c, s, floquet.get(c.name), save_dir) for c, s in todo]
            live = backend.serial or backend.progress_queue is not None
            backend.follow_progress(bar.update)
            for (case, seed, _, _), (record, traj) in backend.map_unordered(_episode_task, args,
                                                                            bar.update if backend.serial else None):
                log.append(record)
                results.append(EpisodeResult(case, seed, record, traj))
                bar.set_postfix_str(f"{case.name} seed {seed}")
                # the steps not shown live: all of them (Ray), or those a truncated episode skipped
                bar.update(steps[case.name] - (record["steps"] if live else 0))
    finally:
        backend.close()
    order = {(c.name, s): i for i, (c, s) in enumerate((c, s) for c in cases for s in seeds)}
    return sorted(results, key=lambda r: order.get((r.case.name, r.seed), len(order)))
