"""Trained Stable-Baselines3 policies with the interface of the analytic controllers.

:class:`SB3Policy` wraps a model (and the ``VecNormalize`` observation statistics it was
trained with, if any) as a policy with ``reset``/``act``, so lc-eval and the training's
periodic evaluation run learned and analytic policies alike. :class:`LearnedPolicy` loads
one from an ``lc-train`` run directory:

- ``DIR/config.json``: how the policy's environment is built (a residual environment id and
  its keywords, see :mod:`baselines.residual`) and how it was trained;
- ``DIR/model.zip``: the model (loadable with SB3's ``Algo.load``);
- ``DIR/vecnormalize.pkl``: the observation normalization, if training used one.
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ALGORITHMS", "LearnedPolicy", "SB3Policy", "algorithm_class", "read_config"]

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


class SB3Policy:
    """A Stable-Baselines3 model as a memoryless policy (deterministic actions).

    Args:
        model: an SB3 algorithm instance.
        normalizer: the ``VecNormalize`` whose observation statistics the model was trained
            with (its ``normalize_obs`` is applied), or None.
    """

    name = "policy"

    def __init__(self, model, normalizer=None):
        self.model = model
        self.normalizer = normalizer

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
        self.directory = Path(directory)
        self.config = read_config(self.directory)
        model = algorithm_class(self.config["algo"]).load(self.directory / model_file, device="cpu")
        normalizer = None
        stats_path = self.directory / "vecnormalize.pkl"
        if stats_path.exists():
            with stats_path.open("rb") as f:
                normalizer = pickle.load(f)  # VecNormalize without its environment: statistics only
        super().__init__(model, normalizer)

    @property
    def env_id(self) -> str:
        return self.config["env_id"]

    @property
    def env_kwargs(self) -> dict[str, Any]:
        return dict(self.config["env_kwargs"])
