"""The files of a policy directory, read without running code from them.

Policies are shared between people, and unpickling a file runs whatever it names. What an
``lc-train`` run directory holds, and how each part is read:

- ``model.zip`` (SB3's format): a JSON ``data`` entry and the networks' tensors. Torch
  tensors are read with ``weights_only`` (SB3 does so). SB3 cloudpickles the ``data``
  values that are not JSON (the spaces, the policy class, schedules, the last rollout's
  buffers); :func:`load_model` hands SB3 every one of them as a custom object, rebuilt from
  ``config.json``, the environment and SB3's own classes, so none is unpickled.
- ``vecnormalize.npz`` (``best_vecnormalize.npz`` beside ``best_model.zip``): the
  observation statistics as arrays, read with ``allow_pickle=False``.
- ``replay_buffer.npz``: the transitions an off-policy buffer holds (not its capacity),
  for ``lc-train --resume``.

A directory with the pickles of earlier versions (``vecnormalize.pkl``,
``replay_buffer.pkl``) and not their ``.npz`` is refused with the reason.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

__all__ = ["ObservationNormalizer", "load_model", "load_normalizer", "load_replay_buffer", "read_replay_buffer",
           "refuse_pickles", "restore_normalizer", "save_normalizer", "save_replay_buffer", "serialized_keys"]

#: the files of earlier versions that only unpickling reads, and what replaces each
PICKLES = {"vecnormalize.pkl": "vecnormalize.npz", "best_vecnormalize.pkl": "best_vecnormalize.npz",
           "replay_buffer.pkl": "replay_buffer.npz"}


def refuse_pickles(directory: Path) -> None:
    """ValueError if ``directory`` holds a pickle without the file that replaces it."""
    for old, new in PICKLES.items():
        if (directory / old).exists() and not (directory / new).exists():
            raise ValueError(f"{directory / old} is a pickle, which runs code when it is loaded; this version reads "
                             f"{new} instead and loads no pickle. Convert a directory you trust by loading it with "
                             f"the version that wrote it, or retrain (the run's seeds rebuild it)")


# --- the observation normalization ---------------------------------------------------------

class ObservationNormalizer:
    """VecNormalize's observation normalization from its statistics: clip((obs − mean) /
    sqrt(var + ε), ±clip_obs).

    Args:
        mean, var: running mean and variance of the observations.
        epsilon: VecNormalize's ε.
        clip_obs: the clip bound.
    """

    def __init__(self, mean: np.ndarray, var: np.ndarray, epsilon: float, clip_obs: float):
        #: the statistics, as VecNormalize names them (``obs_rms.mean``, ``obs_rms.var``)
        self.obs_rms = SimpleNamespace(mean=np.asarray(mean, dtype=np.float64), var=np.asarray(var, dtype=np.float64))
        self.epsilon, self.clip_obs = float(epsilon), float(clip_obs)

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        # VecNormalize's own expression, to the bit
        rms = self.obs_rms
        return np.clip((obs - rms.mean) / np.sqrt(rms.var + self.epsilon), -self.clip_obs, self.clip_obs).astype(np.float32)


_NORMALIZER_KEYS = ("obs_mean", "obs_var", "obs_count", "ret_mean", "ret_var", "ret_count", "epsilon", "clip_obs",
                    "clip_reward", "gamma", "norm_obs", "norm_reward")


def save_normalizer(normalizer, path: Path) -> None:
    """The statistics and settings of a ``VecNormalize`` as ``.npz`` arrays."""
    n = normalizer
    np.savez(path, obs_mean=n.obs_rms.mean, obs_var=n.obs_rms.var, obs_count=n.obs_rms.count, ret_mean=n.ret_rms.mean,
             ret_var=n.ret_rms.var, ret_count=n.ret_rms.count, epsilon=n.epsilon, clip_obs=n.clip_obs,
             clip_reward=n.clip_reward, gamma=n.gamma, norm_obs=n.norm_obs, norm_reward=n.norm_reward)


def _read_normalizer(path: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in _NORMALIZER_KEYS}
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as err:
        raise ValueError(f"{path} is not the observation statistics lc-train writes: {err}") from None
    if arrays["obs_mean"].shape != arrays["obs_var"].shape or not all(np.isfinite(a).all() for a in arrays.values()) \
            or (arrays["obs_var"] < 0).any():
        raise ValueError(f"{path}: the observation statistics are not finite means and variances >= 0 of one shape")
    return arrays


def load_normalizer(path: Path) -> ObservationNormalizer | None:
    """The observation normalization stored at ``path`` (None if it normalized nothing)."""
    a = _read_normalizer(path)
    if not bool(a["norm_obs"]):
        return None
    return ObservationNormalizer(a["obs_mean"], a["obs_var"], float(a["epsilon"]), float(a["clip_obs"]))


def restore_normalizer(path: Path, venv):
    """A ``VecNormalize`` around ``venv`` with the statistics and settings stored at ``path``
    (to continue training)."""
    from stable_baselines3.common.vec_env import VecNormalize

    a = _read_normalizer(path)
    normalizer = VecNormalize(venv, norm_obs=bool(a["norm_obs"]), norm_reward=bool(a["norm_reward"]),
                              clip_obs=float(a["clip_obs"]), clip_reward=float(a["clip_reward"]),
                              gamma=float(a["gamma"]), epsilon=float(a["epsilon"]))
    if normalizer.obs_rms.mean.shape != a["obs_mean"].shape:
        raise ValueError(f"{path}: statistics of observations of shape {a['obs_mean'].shape}, the environment's "
                         f"are {normalizer.obs_rms.mean.shape}")
    normalizer.obs_rms.mean, normalizer.obs_rms.var, normalizer.obs_rms.count = \
        a["obs_mean"].copy(), a["obs_var"].copy(), float(a["obs_count"])
    normalizer.ret_rms.mean, normalizer.ret_rms.var, normalizer.ret_rms.count = \
        a["ret_mean"].copy(), a["ret_var"].copy(), float(a["ret_count"])
    return normalizer


# --- the model --------------------------------------------------------------------------------

def serialized_keys(path: Path) -> list[str]:
    """The entries of an SB3 ``model.zip`` that SB3 would unpickle."""
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as err:
        raise ValueError(f"{path} is not a Stable-Baselines3 model file: {err}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path} is not a Stable-Baselines3 model file: its data is not a JSON object")
    return [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v]


def load_model(cls, path: Path, config: dict[str, Any], observation_space, action_space, env=None, **kwargs):
    """An SB3 model from ``path`` with nothing unpickled: every serialized entry of the file
    replaced by what ``config.json`` (its hyperparameters), the spaces and SB3's classes give.

    Args:
        cls: the SB3 algorithm class.
        path: the ``model.zip``.
        config: the run's ``config.json``.
        observation_space, action_space: the spaces of the run's environment.
        env: the environment to continue training on (None to evaluate).
        **kwargs: passed on to ``cls.load``.
    """
    hyperparams = config.get("hyperparams", {})
    policy = hyperparams.get("policy", "MlpPolicy")
    if policy not in cls.policy_aliases:
        raise ValueError(f"config.json: policy must be one of {', '.join(cls.policy_aliases)}, got {policy!r}")
    noise = config.get("hyperparams", {}).get("action_noise")
    custom = {key: None for key in serialized_keys(path)}
    custom.update({"observation_space": observation_space, "action_space": action_space,
                   "policy_class": cls.policy_aliases[policy],
                   "action_noise": _action_noise(noise, action_space) if env is not None and noise else None})
    # schedules and frequencies as the run's hyperparameters (or SB3's defaults) state them:
    # SB3 turns numbers into its own schedule objects
    defaults = {"train_freq": 1, "clip_range": 0.2, "clip_range_vf": None, "lr_schedule": None}
    for key, default in defaults.items():
        if key in custom:
            custom[key] = _json_value(hyperparams.get(key, default), key)
    return cls.load(path, env=env, custom_objects=custom, **kwargs)


def _json_value(value: Any, key: str) -> Any:
    if value is not None and not isinstance(value, (int, float, list)):
        raise ValueError(f"config.json: {key} must be a number (or a list), got {value!r}")
    return tuple(value) if isinstance(value, list) else value


def _action_noise(std: float, action_space):
    from stable_baselines3.common.noise import NormalActionNoise

    n = action_space.shape[0]
    return NormalActionNoise(np.zeros(n), np.full(n, float(std)))


# --- the replay buffer ------------------------------------------------------------------------

_BUFFER_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def save_replay_buffer(buffer, path: Path) -> None:
    """The transitions an SB3 ``ReplayBuffer`` holds (its first ``pos`` rows, all once full),
    as ``.npz`` arrays."""
    size = buffer.buffer_size if buffer.full else buffer.pos
    arrays = {k: getattr(buffer, k)[:size] for k in _BUFFER_ARRAYS if getattr(buffer, k, None) is not None}
    np.savez(path, **arrays, pos=buffer.pos, full=buffer.full)


def read_replay_buffer(path: Path) -> dict[str, np.ndarray]:
    """The arrays of a stored replay buffer, checked to be complete.

    Raises:
        ValueError: for a file that is not one (cut short, another format).
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            stored = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise ValueError(f"{path} is not the replay buffer lc-train writes (cut short?): {err}") from None
    missing = [k for k in ("pos", "full", "observations", "actions", "rewards", "dones") if k not in stored]
    if missing:
        raise ValueError(f"{path} is not the replay buffer lc-train writes: it lacks {', '.join(missing)}")
    return stored


def load_replay_buffer(buffer, path: Path) -> None:
    """Fill an SB3 ``ReplayBuffer`` (of the same layout) with the transitions stored at ``path``."""
    stored = read_replay_buffer(path)
    pos, full = int(stored.pop("pos")), bool(stored.pop("full"))
    for key, values in stored.items():
        target = getattr(buffer, key, None)
        if key not in _BUFFER_ARRAYS or target is None or values.shape[1:] != target.shape[1:] \
                or len(values) > len(target):
            raise ValueError(f"{path}: {key} of shape {values.shape} does not fit the buffer's "
                             f"{getattr(target, 'shape', None)}")
        target[:len(values)] = values
    buffer.pos, buffer.full = pos % buffer.buffer_size, full or pos >= buffer.buffer_size
