"""Training residual (or from-scratch) policies with Stable-Baselines3, for ``lc-train``.

The training environment is a residual environment (:func:`lc_envs.wrappers.make_residual_env`):
a plant, a base controller (or none), the residual action and the task features. The run
directory receives

- ``config.json``: everything needed to reproduce and to evaluate the run (environment id and
  keywords, base, algorithm, hyperparameters, seed, timesteps, versions);
- ``model.zip`` (SB3's ``Algo.load``), ``best_model.zip`` (best periodic evaluation by
  orbit error), ``vecnormalize.pkl`` if the hyperparameters ask for ``normalize``,
  ``replay_buffer.pkl`` for off-policy algorithms (to ``--resume``);
- ``evaluations.jsonl``: the periodic evaluations (timesteps, mean reward, energy_rmse,
  orbit_error over the evaluation episodes) — the learning curve;
- ``tb/``: TensorBoard logs (SB3's, plus ``eval/*``).

Evaluation episodes use seeds 10_000 + k, never used in training (training seeds derive from
``--seed``).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize
from tqdm import tqdm

import lc_envs  # noqa: F401
from baselines.learned import ALGORITHMS, algorithm_class

__all__ = ["train", "residual_env_id", "EVAL_SEED_OFFSET", "DEFAULT_HYPERPARAMS"]

EVAL_SEED_OFFSET = 10_000

#: defaults per algorithm (overridden by --hyperparams)
DEFAULT_HYPERPARAMS: dict[str, dict[str, Any]] = {
    "sac": {"policy": "MlpPolicy", "learning_rate": 3e-4, "buffer_size": 300_000, "learning_starts": 2_000,
            "batch_size": 256, "gamma": 0.99, "train_freq": 1, "gradient_steps": 1,
            "policy_kwargs": {"net_arch": [256, 256]}},
    "td3": {"policy": "MlpPolicy", "learning_rate": 1e-3, "buffer_size": 300_000, "learning_starts": 2_000,
            "batch_size": 256, "gamma": 0.99, "policy_kwargs": {"net_arch": [256, 256]}},
    "ppo": {"policy": "MlpPolicy", "learning_rate": 3e-4, "n_steps": 2048, "batch_size": 64, "gamma": 0.99},
}
#: keys of the hyperparameter file that are not SB3 constructor arguments
RUN_KEYS = ("normalize", "eval_freq", "eval_episodes")


def residual_env_id(env_id: str) -> str:
    """The residual environment of a plant or residual id (``lc_envs/X-v0`` → ``lc_envs/XResidual-v0``)."""
    if env_id.endswith("Residual-v0"):
        return env_id
    candidate = env_id.replace("-v0", "Residual-v0")
    if candidate not in gym.registry:
        raise ValueError(f"no residual environment for {env_id!r}; use lc_envs/ElasticArm-v0 or lc_envs/FrictionArm-v0")
    return candidate


class _Progress(BaseCallback):
    """A tqdm bar over the environment steps (SB3's own needs the ``rich`` package)."""

    def __init__(self, total: int, show: bool):
        super().__init__()
        self.bar = tqdm(total=total, unit="step", unit_scale=True, disable=not show, dynamic_ncols=True)

    def _on_step(self) -> bool:
        self.bar.update(self.num_timesteps - self.bar.n)
        return True

    def _on_training_end(self) -> None:
        self.bar.close()


class OrbitEvalCallback(BaseCallback):
    """EvalCallback-style: every ``eval_freq`` steps, evaluate on the orbit metrics and keep the best model.

    The deterministic policy runs ``n_episodes`` episodes on seeds ``EVAL_SEED_OFFSET + k``;
    the mean orbit_error decides the best model (``best_model.zip``). Results go to
    ``evaluations.jsonl`` and TensorBoard (``eval/*``).
    """

    def __init__(self, make_env, out_dir: Path, eval_freq: int, n_episodes: int, vecnorm: VecNormalize | None):
        super().__init__()
        self.make_env = make_env
        self.out_dir = out_dir
        self.eval_freq = eval_freq
        self.n_episodes = n_episodes
        self.vecnorm = vecnorm
        self.best = np.inf
        self._next = eval_freq
        self._last = -1
        self._start = time.perf_counter()

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next += self.eval_freq
            self.evaluate()
        return True

    def _on_training_end(self) -> None:
        if self._last != self.num_timesteps:  # the final model is always evaluated: a best model exists
            self.evaluate()

    def evaluate(self) -> dict[str, float]:
        from eval.metrics import episode_metrics
        from eval.orbit import reference_orbit
        from eval.trajectory import rollout

        self._last = self.num_timesteps
        policy = _ModelPolicy(self.model, self.vecnorm)
        rows = []
        for k in range(self.n_episodes):
            env = self.make_env()
            traj = rollout(env, policy, EVAL_SEED_OFFSET + k)
            orbits = {float(h): reference_orbit(env, h) for _, h in traj.schedule}
            m = episode_metrics(traj, orbits)
            rows.append((traj.total_reward, m["energy_rmse"], m["orbit_error"] if m["orbit_error"] is not None
                         else np.nan))
            env.close()
        reward, energy, orbit = (float(np.nanmean(c)) for c in zip(*rows))
        entry = {"timesteps": int(self.num_timesteps), "mean_reward": reward, "energy_rmse": energy,
                 "orbit_error": orbit, "wall_seconds": time.perf_counter() - self._start}
        with (self.out_dir / "evaluations.jsonl").open("a") as f:
            f.write(json.dumps(entry) + "\n")
        for key in ("mean_reward", "energy_rmse", "orbit_error"):
            self.logger.record(f"eval/{key}", entry[key])
        if orbit < self.best:
            self.best = orbit
            self.model.save(self.out_dir / "best_model.zip")
        return entry


class _ModelPolicy:
    """A model being trained, as a policy for :func:`eval.trajectory.rollout`."""

    def __init__(self, model, vecnorm: VecNormalize | None):
        self.model = model
        self.vecnorm = vecnorm

    def reset(self, obs):
        pass

    def act(self, obs):
        if self.vecnorm is not None:
            obs = self.vecnorm.normalize_obs(obs)
        return self.model.predict(obs, deterministic=True)[0]


def train(env_id: str, base: str | None, algo: str, timesteps: int, seed: int, out_dir: Path,
          env_kwargs: dict[str, Any] | None = None, hyperparams: dict[str, Any] | None = None, n_envs: int = 1,
          resume: bool = False, show_progress: bool = True) -> Path:
    """Train and write the run directory; returns the path of ``model.zip``."""
    from eval.report import versions

    if algo not in ALGORITHMS:
        raise ValueError(f"algo must be one of {ALGORITHMS}, got {algo!r}")
    if timesteps < 1 or n_envs < 1:
        raise ValueError("timesteps and n_envs must be >= 1")
    out_dir.mkdir(parents=True, exist_ok=True)
    rid = residual_env_id(env_id)
    kwargs = dict(env_kwargs or {})
    if base is not None:
        kwargs["base"] = base
    gym.make(rid, **kwargs).close()  # fail early on bad keywords
    params = {**DEFAULT_HYPERPARAMS[algo], **(hyperparams or {})}
    run = {k: params.pop(k) for k in RUN_KEYS if k in params}
    from lc_envs.wrappers import RESIDUAL_BASES

    base_name = kwargs.get("base", RESIDUAL_BASES[rid.replace("Residual-v0", "-v0")]["base"])
    config = {"env_id": rid, "env_kwargs": kwargs, "base": base_name, "algo": algo,
              "hyperparams": {**params, **run}, "seed": seed, "timesteps": timesteps, "n_envs": n_envs,
              "versions": versions()}
    config_path = out_dir / "config.json"
    if resume:
        if not config_path.exists():
            raise ValueError(f"--resume: {out_dir} has no config.json")
        previous = json.loads(config_path.read_text())
        for key in ("env_id", "env_kwargs", "algo", "seed", "n_envs"):
            if previous[key] != config[key]:
                raise ValueError(f"--resume: {key} differs from the run in {out_dir} ({previous[key]!r})")
    elif (out_dir / "model.zip").exists():
        raise ValueError(f"{out_dir} already holds a model: pass --resume to continue training, or choose another --out")
    config_path.write_text(json.dumps(config, indent=2))

    import torch

    torch.set_num_threads(1)  # small networks: threads cost more than they give here

    def make_one() -> gym.Env:
        return gym.make(rid, **kwargs)

    vec_cls = SubprocVecEnv if n_envs > 1 else DummyVecEnv
    vec_kwargs = {"start_method": "spawn"} if n_envs > 1 else None
    venv = make_vec_env(rid, n_envs=n_envs, seed=seed, env_kwargs=kwargs, vec_env_cls=vec_cls,
                        vec_env_kwargs=vec_kwargs)
    vecnorm = None
    if run.get("normalize"):
        stats = out_dir / "vecnormalize.pkl"
        vecnorm = VecNormalize.load(stats, venv) if resume and stats.exists() else \
            VecNormalize(venv, norm_obs=True, norm_reward=False)
        venv = vecnorm
    cls = algorithm_class(algo)
    if resume:
        model = cls.load(out_dir / "model.zip", env=venv, device="cpu", tensorboard_log=str(out_dir / "tb"))
        if hasattr(model, "load_replay_buffer") and (out_dir / "replay_buffer.pkl").exists():
            model.load_replay_buffer(out_dir / "replay_buffer.pkl")
        remaining = max(0, timesteps - model.num_timesteps)
    else:
        model = cls(env=venv, seed=seed, device="cpu", tensorboard_log=str(out_dir / "tb"), verbose=0, **params)
        remaining = timesteps
    eval_freq = int(run.get("eval_freq", max(1_000, timesteps // 10)))
    callbacks = CallbackList([
        _Progress(timesteps, show_progress),
        OrbitEvalCallback(make_one, out_dir, eval_freq, int(run.get("eval_episodes", 2)), vecnorm),
    ])
    model.learn(total_timesteps=remaining, callback=callbacks, reset_num_timesteps=not resume,
                tb_log_name=algo, progress_bar=False)
    model.save(out_dir / "model.zip")
    if vecnorm is not None:
        vecnorm.save(out_dir / "vecnormalize.pkl")
    if hasattr(model, "save_replay_buffer"):
        model.save_replay_buffer(out_dir / "replay_buffer.pkl")
    venv.close()
    return out_dir / "model.zip"
