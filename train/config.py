"""What a training run is made of, validated once: :class:`TrainConfig`.

The hyperparameters are SB3 constructor arguments (over :data:`DEFAULT_HYPERPARAMS` of the
algorithm) plus keys of the run itself (:data:`RUN_KEYS`): ``normalize`` (observation
normalization with ``VecNormalize``), ``eval_freq`` (environment steps between evaluations),
``eval_episodes``, ``action_noise`` (the standard deviation of Gaussian exploration noise
on the actions in [−1, 1], for SAC and TD3: a residual should explore near zero) and ``select``
(what the best periodic evaluation is chosen by, :data:`SELECT_BY`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from baselines.learned import ALGORITHMS
from lc_envs.registration import PLANTS, plant_id, residual_id

__all__ = ["DEFAULT_HYPERPARAMS", "EVAL_SEED_OFFSET", "RUN_KEYS", "SELECT_BY", "TrainConfig"]

#: evaluation episodes use seeds EVAL_SEED_OFFSET + k, never used in training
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
#: keys of the hyperparameters that are not SB3 constructor arguments
RUN_KEYS = ("normalize", "eval_freq", "eval_episodes", "action_noise", "select")
#: what the periodic evaluation's best model is chosen by (``select``): the mean orbit error (the
#: default) or energy error, lowest; or the mean episode return, highest (SB3's EvalCallback)
SELECT_BY = ("orbit_error", "energy_rmse", "mean_reward")
#: the numeric hyperparameters checked before training: name -> (integer, lowest, highest, low inclusive)
_NUMERIC = {"learning_rate": (False, 0.0, None, False), "gamma": (False, 0.0, 1.0, False), "tau": (False, 0.0, 1.0, False),
            "buffer_size": (True, 1, None, True), "learning_starts": (True, 0, None, True),
            "batch_size": (True, 1, None, True), "n_steps": (True, 1, None, True), "n_epochs": (True, 1, None, True),
            "gradient_steps": (True, -1, None, True), "eval_freq": (True, 1, None, True),
            "eval_episodes": (True, 1, None, True)}


def _check_numeric(params: dict[str, Any]) -> None:
    """ValueError naming the first numeric hyperparameter that is not a number in its range."""
    for name, (integer, low, high, low_inclusive) in _NUMERIC.items():
        if name not in params:
            continue
        value = params[name]
        kind = "an integer" if integer else "a number"
        ok = not isinstance(value, bool) and isinstance(value, int if integer else (int, float))
        ok = ok and (value >= low if low_inclusive else value > low) and (high is None or value <= high)
        if not ok:
            bounds = (">= " if low_inclusive else "> ") + f"{low:g}" + ("" if high is None else f" and <= {high:g}")
            raise ValueError(f"hyperparameter {name} must be {kind} {bounds}, got {value!r}")


@dataclass(frozen=True)
class TrainConfig:
    """One training run.

    Attributes:
        env_id: a plant id or its residual id (the run trains on the residual id).
        timesteps: total environment (agent) steps.
        algo: ``sac``, ``td3`` or ``ppo``.
        seed: seed of the algorithm and the training environments (>= 0).
        env_kwargs: plant and residual-wrapper keywords (``base`` among them).
        hyperparams: SB3 arguments and :data:`RUN_KEYS`, over the algorithm's defaults.
        n_envs: parallel training environments (subprocesses when > 1).
        gym_packages: modules imported first in every process (packages that declare plants).
    """

    env_id: str
    timesteps: int
    algo: str = "sac"
    seed: int = 0
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    hyperparams: dict[str, Any] = field(default_factory=dict)
    n_envs: int = 1
    gym_packages: tuple[str, ...] = ()

    def __post_init__(self):
        from lc_envs.registration import import_packages

        import_packages(self.gym_packages)
        object.__setattr__(self, "env_id", residual_id(self.env_id))
        if self.algo not in ALGORITHMS:
            raise ValueError(f"algo must be one of {ALGORITHMS}, got {self.algo!r}")
        for name in ("timesteps", "n_envs"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        if not isinstance(self.env_kwargs, dict) or not isinstance(self.hyperparams, dict):
            raise ValueError("env_kwargs and hyperparams must be mappings")
        _check_numeric({**DEFAULT_HYPERPARAMS[self.algo], **self.hyperparams})
        normalize = self.hyperparams.get("normalize", False)
        if not isinstance(normalize, bool):
            raise ValueError(f"normalize must be true or false (a JSON/YAML boolean), got {normalize!r}")
        for name in ("eval_freq", "eval_episodes"):
            value = self.hyperparams.get(name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if self.hyperparams.get("select", SELECT_BY[0]) not in SELECT_BY:
            raise ValueError(f"select must be one of {SELECT_BY}, got {self.hyperparams['select']!r}")
        noise = self.hyperparams.get("action_noise")
        if noise is not None:
            if self.algo == "ppo":
                raise ValueError("action_noise applies to sac and td3 (PPO explores through its own policy)")
            if isinstance(noise, bool) or not isinstance(noise, (int, float)) or not 0.0 < noise <= 1.0:
                raise ValueError(f"action_noise must be a standard deviation in (0, 1], got {noise!r}")

    @property
    def base(self) -> str:
        """The base controller's name (``none`` when learning from scratch)."""
        return str(self.env_kwargs.get("base", PLANTS[plant_id(self.env_id)].residual_base))

    @property
    def sb3_kwargs(self) -> dict[str, Any]:
        """The SB3 constructor arguments: the defaults updated by the hyperparameters."""
        params = {**DEFAULT_HYPERPARAMS[self.algo], **self.hyperparams}
        return {k: v for k, v in params.items() if k not in RUN_KEYS}

    @property
    def first_update(self) -> int:
        """The agent steps before the first gradient step: ``learning_starts`` (SAC, TD3) or
        one rollout of ``n_steps`` per environment (PPO)."""
        params = self.sb3_kwargs
        if self.algo == "ppo":
            return int(params["n_steps"]) * self.n_envs
        return int(params["learning_starts"])

    @property
    def normalize(self) -> bool:
        return bool(self.hyperparams.get("normalize", False))

    @property
    def eval_freq(self) -> int:
        return int(self.hyperparams.get("eval_freq", max(1_000, self.timesteps // 10)))

    @property
    def action_noise(self) -> float | None:
        """Standard deviation of Gaussian exploration noise on the actions in [−1, 1] (SAC, TD3)."""
        value = self.hyperparams.get("action_noise")
        return None if value is None else float(value)

    @property
    def eval_episodes(self) -> int:
        return int(self.hyperparams.get("eval_episodes", 2))

    @property
    def select(self) -> str:
        """The evaluation metric the best model is chosen by (:data:`SELECT_BY`)."""
        return str(self.hyperparams.get("select", SELECT_BY[0]))

    def to_json(self) -> dict[str, Any]:
        """The ``config.json`` fields of the run (with the resolved hyperparameters)."""
        return {"env_id": self.env_id, "env_kwargs": self.env_kwargs, "base": self.base, "algo": self.algo,
                "hyperparams": {**self.sb3_kwargs, **{k: self.hyperparams[k] for k in RUN_KEYS
                                                      if k in self.hyperparams}},
                "seed": self.seed, "timesteps": self.timesteps, "n_envs": self.n_envs}

    def replace(self, **changes: Any) -> TrainConfig:
        return dataclasses.replace(self, **changes)
