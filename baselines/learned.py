"""Trained Stable-Baselines3 policies, loaded from an ``lc-train`` output directory.

``DIR/config.json`` says how the policy's environment is built (a residual environment id
and its keywords, see :mod:`lc_envs.wrappers`), ``DIR/model.zip`` is the model (loadable
with SB3's ``Algo.load``) and ``DIR/vecnormalize.pkl`` the observation normalization, if
training used one. :class:`LearnedPolicy` exposes the same ``reset``/``act`` interface as the
analytic controllers, so lc-eval runs both alike.
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ALGORITHMS", "LearnedPolicy", "algorithm_class", "read_config"]

ALGORITHMS = ("sac", "td3", "ppo")


def algorithm_class(name: str):
    """The SB3 class of an algorithm name (``sac``, ``td3``, ``ppo``)."""
    from stable_baselines3 import PPO, SAC, TD3

    return {"sac": SAC, "td3": TD3, "ppo": PPO}[name]


def read_config(directory: str | Path) -> dict[str, Any]:
    """The ``config.json`` of a training run."""
    path = Path(directory) / "config.json"
    if not path.exists():
        raise ValueError(f"{directory} is not an lc-train output directory (no config.json)")
    return json.loads(path.read_text())


class LearnedPolicy:
    """A trained policy acting on the environment described by its ``config.json``.

    Args:
        directory: the ``lc-train --out`` directory.
        model_file: ``model.zip`` (the final model) or ``best_model.zip`` (best evaluation).
    """

    name = "policy"

    def __init__(self, directory: str | Path, model_file: str = "model.zip"):
        self.directory = Path(directory)
        self.config = read_config(self.directory)
        algo = algorithm_class(self.config["algo"])
        self.model = algo.load(self.directory / model_file, device="cpu")
        self._obs_rms = None
        stats_path = self.directory / "vecnormalize.pkl"
        if stats_path.exists():
            with stats_path.open("rb") as f:
                vecnorm = pickle.load(f)
            self._obs_rms = (vecnorm.obs_rms.mean, np.sqrt(vecnorm.obs_rms.var + vecnorm.epsilon), vecnorm.clip_obs)

    @property
    def env_id(self) -> str:
        return self.config["env_id"]

    @property
    def env_kwargs(self) -> dict[str, Any]:
        return dict(self.config["env_kwargs"])

    def reset(self, obs: np.ndarray) -> None:
        """The policy is memoryless (the base controller's state lives in the environment)."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic action for one observation."""
        if self._obs_rms is not None:
            mean, std, clip = self._obs_rms
            obs = np.clip((obs - mean) / std, -clip, clip)
        action, _ = self.model.predict(obs, deterministic=True)
        return action

    def state_dict(self) -> dict[str, np.ndarray]:
        return {}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        pass
