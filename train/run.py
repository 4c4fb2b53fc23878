"""Train a residual (or from-scratch) policy with Stable-Baselines3 and write its run directory.

The training environment is a residual environment (:func:`baselines.residual.make_residual_env`):
a plant, a base controller (or none), the residual action and the task features. The run
directory receives

- ``config.json``: everything needed to reproduce and to evaluate the run (environment id and
  keywords, base, algorithm, hyperparameters, seed, timesteps, versions);
- ``model.zip`` (SB3's ``Algo.load``), ``best_model.zip`` (best periodic evaluation by
  orbit error, or the run key ``select``), ``vecnormalize.npz`` if the hyperparameters ask for ``normalize``,
  ``replay_buffer.npz`` for off-policy algorithms (to ``--resume``; the transitions it holds);
- ``evaluations.jsonl``: the periodic evaluations (timesteps, mean reward, energy_rmse,
  orbit_error over the evaluation episodes): the learning curve;
- ``tb/``: TensorBoard logs (SB3's, plus ``eval/*``).

Evaluation episodes use seeds ``EVAL_SEED_OFFSET + k``, never used in training (training
seeds derive from the run's seed). ``resume=True`` extends a finished or interrupted run of
the same configuration to more timesteps; it never shortens one.
"""

from __future__ import annotations

import functools
import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

from baselines.learned import algorithm_class
from baselines.policy_files import (
    load_model,
    load_normalizer,
    load_replay_buffer,
    read_replay_buffer,
    refuse_pickles,
    restore_normalizer,
    save_normalizer,
    save_replay_buffer,
)
from eval.records import versions
from lc_envs.registration import import_packages, make_env
from train.callbacks import OrbitEvalCallback, ProgressBar, StopOnInterrupt, score
from train.config import TrainConfig

__all__ = ["TrainingBudgetWarning", "train"]


class TrainingBudgetWarning(UserWarning):
    """A training budget that ends before the algorithm's first gradient step."""

#: fields of config.json that a resumed run must share with the run it extends
_IDENTITY = ("env_id", "env_kwargs", "algo", "seed", "n_envs", "hyperparams")


def _check_resume(config: TrainConfig, out_dir: Path) -> dict[str, Any]:
    """The previous run's config.json, checked to be the same run; raises ValueError otherwise."""
    path = out_dir / "config.json"
    if not path.exists() or not (out_dir / "model.zip").exists():
        raise ValueError(f"--resume: {out_dir} holds no finished or saved run (config.json and model.zip)")
    try:
        previous = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"--resume: {path} is not valid JSON: {err}") from None
    current = config.to_json()
    for key in _IDENTITY:
        if previous.get(key) != current[key]:
            raise ValueError(f"--resume: {key} differs from the run in {out_dir}: "
                             f"{previous.get(key)!r} there, {current[key]!r} now")
    return previous


def _best_so_far(out_dir: Path, select: str) -> float:
    path = out_dir / "evaluations.jsonl"
    if not path.exists():
        return np.inf
    return min((score(json.loads(line), select) for line in path.read_text().splitlines() if line.strip()),
               default=np.inf)


def train(config: TrainConfig, out_dir: Path, resume: bool = False, show_progress: bool = True) -> Path:
    """Train and write the run directory; returns the path of ``model.zip``.

    Raises:
        ValueError: bad keywords, an existing run without ``resume``, or a ``resume`` that
            would change the run or not extend it.
        KeyboardInterrupt: SIGINT during training, after the run so far is saved.
    """
    out_dir = Path(out_dir)
    if config.timesteps <= config.first_update:
        warnings.warn(f"--timesteps {config.timesteps} takes no gradient step: the first comes after "
                      f"{config.first_update} steps ({'n_steps x n_envs' if config.algo == 'ppo' else 'learning_starts'}); "
                      f"train for more than {config.first_update} steps or lower it", TrainingBudgetWarning, stacklevel=2)
    make_env(config.env_id, **config.env_kwargs).close()  # fail early on bad keywords
    cls = algorithm_class(config.algo)
    if resume:
        _check_resume(config, out_dir)
        refuse_pickles(out_dir)
        probe = make_env(config.env_id, **config.env_kwargs)
        stored = json.loads((out_dir / "config.json").read_text())
        done = load_model(cls, out_dir / "model.zip", stored, probe.observation_space, probe.action_space,
                          device="cpu").num_timesteps
        probe.close()
        # every file the run continues from reads, before config.json is rewritten
        if (out_dir / "vecnormalize.npz").exists():
            load_normalizer(out_dir / "vecnormalize.npz")
        if (out_dir / "replay_buffer.npz").exists():
            read_replay_buffer(out_dir / "replay_buffer.npz")
        if config.timesteps <= done:
            raise ValueError(f"--resume: the run in {out_dir} has {done} timesteps already; --timesteps "
                             f"({config.timesteps}) must be larger to extend it")
    elif (out_dir / "model.zip").exists():
        raise ValueError(f"{out_dir} already holds a model: pass --resume to continue training, or choose another --out")
    out_dir.mkdir(parents=True, exist_ok=True)
    if not resume:  # a run that failed before saving a model left nothing to continue from
        (out_dir / "evaluations.jsonl").unlink(missing_ok=True)
    (out_dir / "config.json").write_text(json.dumps({**config.to_json(), "versions": versions()}, indent=2))

    import torch

    torch.set_num_threads(1)  # small networks: threads cost more than they give here

    vec_cls = SubprocVecEnv if config.n_envs > 1 else DummyVecEnv
    vec_kwargs = {"start_method": "spawn"} if config.n_envs > 1 else None
    venv = make_vec_env(functools.partial(_make_env, config.gym_packages, config.env_id), n_envs=config.n_envs,
                        seed=config.seed,
                        env_kwargs=config.env_kwargs,
                        vec_env_cls=vec_cls, vec_env_kwargs=vec_kwargs)
    normalizer = None
    if config.normalize:
        stats = out_dir / "vecnormalize.npz"
        normalizer = restore_normalizer(stats, venv) if resume and stats.exists() else \
            VecNormalize(venv, norm_obs=True, norm_reward=False)
        venv = normalizer
    tb = str(out_dir / "tb")
    if resume:
        model = load_model(cls, out_dir / "model.zip", config.to_json(), venv.observation_space, venv.action_space,
                           env=venv, device="cpu", tensorboard_log=tb)
        if hasattr(model, "replay_buffer") and (out_dir / "replay_buffer.npz").exists():
            load_replay_buffer(model.replay_buffer, out_dir / "replay_buffer.npz")
        remaining = config.timesteps - model.num_timesteps
    else:
        noise = {}
        if config.action_noise is not None:
            n = venv.action_space.shape[0]
            noise = {"action_noise": NormalActionNoise(np.zeros(n), np.full(n, config.action_noise))}
        model = cls(env=venv, seed=config.seed, device="cpu", tensorboard_log=tb, verbose=0, **noise,
                    **config.sb3_kwargs)
        remaining = config.timesteps
    stop = StopOnInterrupt()
    callbacks = CallbackList([
        stop,
        ProgressBar(config.timesteps, show_progress),
        OrbitEvalCallback(lambda: make_env(config.env_id, **config.env_kwargs), out_dir, config.eval_freq,
                          config.eval_episodes, normalizer,
                          best=_best_so_far(out_dir, config.select) if resume else np.inf, select=config.select),
    ])
    try:
        # log_interval=1: SB3's rollout/ curves from the first episode (its default waits for four)
        model.learn(total_timesteps=remaining, callback=callbacks, reset_num_timesteps=not resume, log_interval=1,
                    tb_log_name=config.algo, progress_bar=False)
    finally:  # an interrupted run is saved too, so that --resume can extend it
        _save(model, normalizer, out_dir)
        venv.close()
    if stop.interrupted:  # stopped cleanly at a step: the caller reports it as an interrupt
        raise KeyboardInterrupt
    return out_dir / "model.zip"


def _make_env(packages: tuple[str, ...], env_id: str, **kwargs):
    """``make_env`` after importing ``packages`` (a subprocess environment imports them itself)."""
    import_packages(packages)
    return make_env(env_id, **kwargs)


def _save(model, normalizer, out_dir: Path) -> None:
    model.save(out_dir / "model.zip")
    if normalizer is not None:
        save_normalizer(normalizer, out_dir / "vecnormalize.npz")
    if getattr(model, "replay_buffer", None) is not None:
        save_replay_buffer(model.replay_buffer, out_dir / "replay_buffer.npz")
