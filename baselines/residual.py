"""Residual-action and task-feature wrappers, for learning on top of the analytic controllers.

- :class:`ResidualAction`: the agent's action a ∈ [−1, 1]ᵏ is added to an analytic base
  controller's torque, u = u_base(obs) + scale · r(a), clipped to the motor limits. With
  ``mode="torque"`` r(a) = a (one entry per motor); with ``mode="nullspace"`` a is one number
  and r(a) = Nᵀ a, a generalized force along the dynamically consistent nullspace direction:
  in the transformed dynamics J_N⁻ᵀ Nᵀ = [0; 1] (J^{+M}ᵀ Nᵀ = 0), so it acts on the motion
  along the submanifold only and cannot fight the constraint controller. (For the elastic
  arm the residual is a motor torque, which reaches the links through the springs.) The base
  runs at every control tick; with ``action_repeat=k`` the residual is held for k ticks and
  their rewards are summed. ``a = 0`` reproduces the base controller bit for bit.
- :class:`TaskFeatures`: appends the task features (H̃, x, ẋ, v) to the observation (which
  already holds the plant state and H_d), and optionally the base controller's internal
  state.
- :func:`make_residual_env`: the registered ``lc_envs/ElasticArmResidual-v0`` and
  ``lc_envs/FrictionArmResidual-v0`` (each plant with its analytic base; the ids are
  registered by :mod:`lc_envs.registration` with a string entry point to this function).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from baselines.policy import AnalyticController
from baselines.registry import make_controller
from lc_envs.registration import ELASTIC_ARM, FRICTION_ARM
from lc_envs.validation import as_scalar

__all__ = ["MODES", "RESIDUAL_BASES", "ResidualAction", "TaskFeatures", "make_residual_env"]

#: the residual's action spaces (module docstring)
MODES = ("torque", "nullspace")

#: default base controller and residual scale [N m] per plant and mode
RESIDUAL_BASES = {
    ELASTIC_ARM: {"base": "elastic-lc", "scale": {"torque": 20.0, "nullspace": 20.0}},
    FRICTION_ARM: {"base": "friction-lc", "scale": {"torque": 2.0, "nullspace": 2.0}},
}


class ResidualAction(gym.Wrapper):
    """u = u_base(obs) + scale · r(a), a ∈ [−1, 1] (see the module docstring).

    Args:
        env: an lc_envs environment.
        base: registry name of the base controller, a controller instance, or ``"none"``
            (no base: u = scale · r(a), reinforcement learning from scratch).
        scale: residual torque at |a| = 1 [N m] (> 0).
        mode: ``"torque"`` (one residual per motor) or ``"nullspace"`` (one, along Nᵀ).
        action_repeat: control ticks per agent step (the residual is held, the base is not).
        base_kwargs: options for the base controller (:func:`baselines.make_controller`).
    """

    def __init__(self, env: gym.Env, base: Any, scale: float, mode: str = "torque", action_repeat: int = 1,
                 base_kwargs: dict[str, Any] | None = None):
        super().__init__(env)
        if not isinstance(mode, str) or mode not in MODES:
            raise ValueError(f"mode must be 'torque' or 'nullspace', got {mode!r}")
        if isinstance(action_repeat, bool) or not isinstance(action_repeat, (int, np.integer)) or action_repeat < 1:
            raise ValueError(f"action_repeat must be an integer >= 1, got {action_repeat!r}")
        self.scale = as_scalar(scale, "scale", low=0.0, low_inclusive=False)
        self.mode = mode
        self.action_repeat = int(action_repeat)
        if isinstance(base, AnalyticController):
            if base_kwargs:
                raise ValueError("base_kwargs apply only when base is a controller name")
            base.check_env(env)
            self.base = base
        elif base is None or base == "none":
            if base_kwargs:
                raise ValueError("base_kwargs need a base controller")
            self.base = None
        elif isinstance(base, str):
            if base_kwargs is not None and not isinstance(base_kwargs, dict):
                raise ValueError(f"base_kwargs must be a dict of controller options, got {base_kwargs!r}")
            self.base = make_controller(base, env, **(base_kwargs or {}))
        else:
            raise ValueError(f"base must be a controller name, a controller or 'none', got {base!r}")
        self._plant = env.unwrapped
        self._high = self._plant.torque_limit  # float64, as the plant clips
        self._low = -self._high
        n = 1 if mode == "nullspace" else self._plant.action_space.shape[0]
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        self._obs: np.ndarray | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset the plant and the base controller; ``options["base_state"]`` (a
        :meth:`base_state_dict`) then restores the base controller's internal state, the
        other options go to the plant."""
        options = dict(options or {})
        base_state = options.pop("base_state", None)
        if base_state is not None and self.base is None:
            raise ValueError("options['base_state'] needs a base controller")
        obs, info = self.env.reset(seed=seed, options=options or None)
        if self.base is not None:
            self.base.reset(obs)
            if base_state is not None:
                self.base.load_state_dict(base_state)
        self._obs = obs
        return obs, info

    def base_state_dict(self) -> dict[str, np.ndarray] | None:
        """A copy of the base controller's internal state (None without a base)."""
        return None if self.base is None else self.base.state_dict()

    def residual_torque(self, action: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """scale · r(a) [N m] for the plant state in ``obs``."""
        if self.mode == "torque":
            return self.scale * action
        n_row = self._plant.task.nullspace.projector(obs[self._plant.obs_slices["q"]])
        return (self.scale * float(action[0])) * n_row

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"residual action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"residual action contains NaN or inf: {a.tolist()}")
        a = np.clip(a, -1.0, 1.0)
        total = 0.0
        for _ in range(self.action_repeat):
            u_base = self.base.act(self._obs) if self.base is not None else np.zeros_like(self._high)
            u_res = self.residual_torque(a, self._obs)
            u = np.minimum(np.maximum(u_base + u_res, self._low), self._high)
            obs, reward, terminated, truncated, info = self.env.step(u)
            total += float(reward)
            self._obs = obs
            if terminated or truncated:
                break
        info = dict(info, base_torque=u_base, residual_torque=u_res)
        return obs, total, terminated, truncated, info


class TaskFeatures(gym.Wrapper):
    """Observation = [plant state, H_d, H̃, x, ẋ, v] (+ the base controller's internal state).

    The features come from the environment's ``info`` (exact plant quantities even with
    observation noise). ``obs_slices`` of the result names the new parts.

    Args:
        env: an lc_envs environment, possibly wrapped in :class:`ResidualAction`.
        base_state: also append the base controller's internal state (needs a
            :class:`ResidualAction` inside).
    """

    def __init__(self, env: gym.Env, base_state: bool = False):
        super().__init__(env)
        plant = env.unwrapped
        self._residual = _find_residual(env) if base_state else None
        if base_state and (self._residual is None or self._residual.base is None):
            raise ValueError("base_state=True needs a ResidualAction wrapper with a base controller inside")
        m = plant.task.constraint.dim
        n_obs = plant.observation_space.shape[0]
        self.obs_slices = dict(plant.obs_slices)
        start = n_obs
        for name, size in (("H_tilde", 1), ("x", m), ("xdot", m), ("v", 1)):
            self.obs_slices[name] = slice(start, start + size)
            start += size
        if self._residual is not None:
            size = sum(np.size(v) for v in self._residual.base.state_dict().values())
            self.obs_slices["base_state"] = slice(start, start + size)
            start += size
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(start,), dtype=np.float64)

    def _features(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        parts = [obs, [info["H_tilde"]], info["x"], info["xdot"], [info["v"]]]
        if self._residual is not None:
            parts += [np.ravel(v) for v in self._residual.base.state_dict().values()]
        return np.concatenate(parts).astype(np.float64)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._last = self._features(obs, info)
        return self._last, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if info["diverged"]:  # the plant repeats its last valid observation: so do the features
            return self._last.copy(), reward, terminated, truncated, info
        self._last = self._features(obs, info)
        return self._last, reward, terminated, truncated, info


def _find_residual(env: gym.Env) -> ResidualAction | None:
    while isinstance(env, gym.Wrapper):
        if isinstance(env, ResidualAction):
            return env
        env = env.env
    return None


_WRAPPER_KEYS = ("base", "scale", "mode", "action_repeat", "base_kwargs", "base_state")


def make_residual_env(plant_id: str, **kwargs: Any) -> gym.Env:
    """``TaskFeatures(ResidualAction(gym.make(plant_id, **env_kwargs)))``.

    Keywords: ``base`` (controller name, default the plant's analytic controller; ``"none"``
    for learning from scratch), ``scale`` [N m] (default per plant and mode; without a base,
    the motor torque limit), ``mode``, ``action_repeat``, ``base_kwargs``, ``base_state``;
    every other keyword goes to the plant (see its environment).
    """
    defaults = RESIDUAL_BASES[plant_id]
    wrapper = {k: kwargs.pop(k) for k in list(kwargs) if k in _WRAPPER_KEYS}
    mode = wrapper.get("mode", "torque")
    if not isinstance(mode, str) or mode not in MODES:
        raise ValueError(f"mode must be 'torque' or 'nullspace', got {mode!r}")
    base = wrapper.get("base", defaults["base"])
    plant = gym.make(plant_id, disable_env_checker=True, **kwargs)  # the outer gym.make checks the wrapped env
    if "scale" in wrapper:
        scale = wrapper["scale"]
    elif base in (None, "none"):
        scale = float(np.max(plant.unwrapped.torque_limit))
    else:
        scale = defaults["scale"][mode]
    env = ResidualAction(plant, base, scale, mode=mode, action_repeat=wrapper.get("action_repeat", 1),
                         base_kwargs=wrapper.get("base_kwargs"))
    return TaskFeatures(env, base_state=bool(wrapper.get("base_state", False)))
