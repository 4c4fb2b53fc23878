"""Trained Stable-Baselines3 policies with the interface of the analytic controllers.

:class:`SB3Policy` wraps a model (and the ``VecNormalize`` observation statistics it was
trained with, if any) as a policy with ``reset``/``act``, so lc-eval and the training's
periodic evaluation run learned and analytic policies alike. :class:`LearnedPolicy` loads
one from an ``lc-train`` run directory:

- ``DIR/config.json``: how the policy's environment is built (a residual environment id and
  its keywords, see :mod:`baselines.residual`) and how it was trained;
- ``DIR/model.zip``: the model (SB3's format);
- ``DIR/vecnormalize.npz``: the observation normalization, if training used one
  (``best_vecnormalize.npz``: its statistics when ``best_model.zip`` was saved).

Nothing in the directory is unpickled (:mod:`baselines.policy_files`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ALGORITHMS", "LearnedPolicy", "SB3Policy", "algorithm_class", "read_config"]

ALGORITHMS = ("sac", "td3", "ppo")


def algorithm_class(name: str):
    """The SB3 class of an algorithm name (``sac``, ``td3``, ``ppo``)."""
    from stable_baselines3 import PPO, SAC, TD3

    return {"sac": SAC, "td3": TD3, "ppo": PPO}[name]


#: the keys of ``config.json`` that evaluating a run needs
CONFIG_KEYS = ("env_id", "env_kwargs", "algo", "base")


def read_config(directory: str | Path, model_file: str = "model.zip") -> dict[str, Any]:
    """The ``config.json`` of a training run, checked: the keys evaluation needs, a known
    algorithm and the model file.

    Raises:
        ValueError: naming what is missing or wrong.
    """
    directory = Path(directory)
    path = directory / "config.json"
    if not path.is_file():
        raise ValueError(f"{directory} is not an lc-train run directory (no config.json)")
    try:
        config = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{path} is not valid JSON: {err}") from None
    missing = [k for k in CONFIG_KEYS if not isinstance(config, dict) or k not in config]
    if missing:
        raise ValueError(f"{path} lacks {', '.join(missing)}: not a complete lc-train run")
    if config["algo"] not in ALGORITHMS:
        raise ValueError(f"{path}: algo must be one of {', '.join(ALGORITHMS)}, got {config['algo']!r}")
    if not (directory / model_file).is_file():
        raise ValueError(f"{directory} holds no {model_file} (the run has not saved a model)")
    return config


class SB3Policy:
    """A Stable-Baselines3 model as a memoryless policy (deterministic actions).

    Args:
        model: an SB3 algorithm instance.
        normalizer: the observation normalization the model was trained with (an
            :class:`~baselines.policy_files.ObservationNormalizer`, or a live ``VecNormalize``:
            its ``normalize_obs`` is applied), or None.
    """

    name = "policy"

    def __init__(self, model, normalizer=None):
        self.model = model
        self.normalizer = normalizer

    @property
    def observation_space(self):
        return self.model.observation_space

    def check_env(self, env) -> None:
        """Raise ValueError if ``env``'s observations are not laid out as the model's, or a
        wrapper changes the spaces the model acts in."""
        from baselines.protocol import check_unwrapped_spaces

        if hasattr(env, "unwrapped"):
            check_unwrapped_spaces(env, self.name)
        if env.observation_space.shape != self.model.observation_space.shape:
            raise ValueError(f"the policy's observations have shape {self.model.observation_space.shape}, the "
                             f"environment's {env.observation_space.shape}: another observation layout")
        stats = None if self.normalizer is None else np.shape(self.normalizer.obs_rms.mean)
        if stats is not None and stats != self.model.observation_space.shape:
            raise ValueError(f"the observation normalization has statistics of shape {stats}, the policy's "
                             f"observations {self.model.observation_space.shape}: a vecnormalize.npz of another run")

    def reset(self, obs: np.ndarray) -> None:
        """Nothing to initialize: the base controller's state lives in the environment wrapper."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic action for one observation."""
        if self.normalizer is not None:
            obs = self.normalizer.normalize_obs(obs)
        return self.model.predict(obs, deterministic=True)[0]

    def state_dict(self) -> dict[str, np.ndarray]:
        return {}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        pass


class LearnedPolicy(SB3Policy):
    """The policy of an ``lc-train`` run directory.

    Args:
        directory: the ``lc-train --out`` directory.
        model_file: ``model.zip`` (the final model) or ``best_model.zip`` (best evaluation).
    """

    def __init__(self, directory: str | Path, model_file: str = "model.zip"):
        from baselines.policy_files import load_model, load_normalizer, refuse_pickles
        from lc_envs.registration import make_env

        self.directory = Path(directory)
        self.config = read_config(self.directory, model_file)
        refuse_pickles(self.directory)
        env = make_env(self.config["env_id"], **self.config["env_kwargs"])  # its spaces, as the run built them
        try:
            model = load_model(algorithm_class(self.config["algo"]), self.directory / model_file, self.config,
                               env.observation_space, env.action_space, device="cpu")
        finally:
            env.close()
        # each model with the normalization statistics it was saved with
        stats = self.directory / ("best_vecnormalize.npz" if model_file == "best_model.zip" else "vecnormalize.npz")
        super().__init__(model, load_normalizer(stats) if stats.exists() else None)

    def check_env(self, env) -> None:
        """Raise ValueError if ``env`` is not the environment the policy was trained on."""
        if env.unwrapped.spec is not None and env.spec is not None and env.spec.id != self.env_id:
            raise ValueError(f"the policy in {self.directory} was trained on {self.env_id}, not on {env.spec.id}")
        super().check_env(env)

    @property
    def env_id(self) -> str:
        return self.config["env_id"]

    @property
    def env_kwargs(self) -> dict[str, Any]:
        return dict(self.config["env_kwargs"])
