"""Residual-action and task-feature wrappers, for learning on top of the analytic controllers.

- :class:`ResidualAction`: the agent's action a ∈ [−1, 1]ᵏ corrects an analytic base
  controller. Eight modes, for the ways a base can fall short:

  - ``"torque"``: u = u_base + scale · a, one entry per motor;
  - ``"nullspace"``: u = u_base + scale · a Nᵀ, one entry: a generalized force along the
    dynamically consistent nullspace direction; in the transformed dynamics
    J_N⁻ᵀ Nᵀ = [0; 1] (J^{+M}ᵀ Nᵀ = 0), so it moves the arm along the submanifold only and
    cannot fight the constraint controller (nor remove a constraint offset);
  - ``"link"``: scale · a (one entry per link joint) is added to the link torque the base's
    law asks for (``AnalyticController.act(obs, link_torque=...)``): the desired link torque
    τ_d of an elastic-joint design, which its torque loop then realizes, the motor torque of
    a rigid one. On an elastic arm a torque added at the motors is partly rejected by the
    base's torque loop, which sees it as a disturbance; added to τ_d it passes through;
  - ``"link_target"``: ``"link"`` plus one entry that moves the energy the base regulates,
    H_d → H_d (1 + target_scale · a[-1]). A base with a wrong model regulates its model's
    energy, not the plant's; no torque removes that offset without fighting the base's
    energy loop, while a shifted target removes it through that loop;
  - ``"push"``: one entry, a generalized force along the nullspace direction as in
    ``"nullspace"``, scale · g a Nᵀ, gated by the energy deficit the base's model measures:
    g = 0 while H_base ≥ 0.9 H_d, 1 at H_base ≤ 0.7 H_d, linear in between
    (:data:`PUSH_GATE`), with H_base the energy the base's own model assigns to the measured
    state. The force is there to restart and recover an arm that friction has slowed or
    stopped (a base whose energy loop works through the motion, its pumping torque ∝ v,
    exerts nothing on an arm at rest); on the cycle it is gated off, and the base acts alone.

  A base that corrects its own model (``base="friction-lc+adaptation"`` and the like,
  :mod:`baselines.adaptation`) adapts from the measured motion at every control tick, under
  the residual as without it.

  The base runs at every control tick; with ``action_repeat=k`` the residual is held for k
  ticks and their rewards are summed: the motion is the same as at ``action_repeat=1`` with
  the action held by the caller for k steps. ``a = 0`` reproduces the base controller bit
  for bit. ``base_randomization`` draws base options anew at every reset (domain
  randomization over the base's model error, from a generator seeded by
  ``reset(seed=...)``). A base that fails (no constrained minimum, non-finite torques) ends
  the episode with ``truncated=True`` and the reason in ``info``.
- :class:`TaskFeatures`: appends the task features (H̃, x, ẋ, v) to the observation (which
  already holds the measured plant state and H_d), computed from the measured state with the
  base's model (the plant's nominal model without a base), the base's own energy error
  (with its internal state) and optionally the base controller's internal state.
- :class:`ZeroResidual`: the policy a ≡ 0, for evaluating what a residual environment does
  without an agent (the base alone).
- :func:`make_residual_env`: the registered ``lc_envs/ElasticArmResidual-v0`` and
  ``lc_envs/FrictionArmResidual-v0`` (each plant with its analytic base; the ids are
  registered by :mod:`lc_envs.registration` with a string entry point to this function).

**The observation contract.** What the agent observes is the measured plant state (with the
plant's noise and delay), H_d, and what the base and the features compute from it with their
own models: nothing of the plant's ``info``. The exact plant quantities in ``info`` (H, x,
ẋ, v of the true state) are for the training reward and the metrics only
(``tests/test_observation_contract.py``).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from baselines.policy import AnalyticController
from baselines.registry import make_controller
from lc_envs.constrained_minimum import ConstrainedMinimumError
from lc_envs.registration import ELASTIC_ARM, FRICTION_ARM, check_episode_steps, make_env, residual_id
from lc_envs.validation import as_scalar

__all__ = ["MODES", "PUSH_GATE", "RESIDUAL_BASES", "RESIDUAL_DEFAULTS", "ResidualAction",
           "TaskFeatures", "ZeroResidual", "make_residual_env"]

#: the residual's action spaces (module docstring)
MODES = ("torque", "nullspace", "link", "link_target", "push")
_BASE_MODES = ("link", "link_target", "push")
#: the modes whose action passes through the base's law as a link torque
_LINK_MODES = ("link", "link_target")
#: the modes whose entry is a force along the nullspace direction
_NULLSPACE_MODES = ("nullspace", "push")
#: the energy deficits 1 − H_base/H_d where the push starts and reaches its full scale
PUSH_GATE = (0.1, 0.3)

#: default base controller and residual scale [N m] per plant and mode
RESIDUAL_BASES = {
    ELASTIC_ARM: {"base": "elastic-lc", "scale": {"torque": 20.0, "nullspace": 20.0, "link": 5.0, "link_target": 5.0,
                                                  "push": 20.0}},
    FRICTION_ARM: {"base": "friction-lc", "scale": {"torque": 2.0, "nullspace": 2.0, "link": 2.0, "link_target": 2.0,
                                                    "push": 2.0}},
}


class ResidualAction(gym.Wrapper):
    """An analytic base controller corrected by the agent's action (see the module docstring).

    Args:
        env: an lc_envs environment.
        base: registry name of the base controller (``"friction-lc+adaptation"`` and the like
            included), a controller instance, or ``"none"`` (no base: u = scale · a,
            reinforcement learning from scratch; modes ``torque`` and ``nullspace`` only).
        scale: residual torque at |a| = 1 [N m] (> 0).
        mode: one of :data:`MODES`.
        action_repeat: control ticks per agent step (the residual is held, the base is not).
        base_kwargs: options for the base controller (:func:`baselines.make_controller`).
        target_scale: relative shift of the base's energy target at |a[-1]| = 1
            (``link_target``; in (0, 1]).
        base_randomization: base options drawn uniformly at each reset, name -> (low, high),
            e.g. ``{"model_mass_scale": (0.85, 1.15)}`` (needs a base given by name).
    """

    def __init__(self, env: gym.Env, base: Any, scale: float, mode: str = "torque", action_repeat: int = 1,
                 base_kwargs: dict[str, Any] | None = None, target_scale: float = 0.3,
                 base_randomization: dict[str, Any] | None = None):
        super().__init__(env)
        if not isinstance(mode, str) or mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if isinstance(action_repeat, bool) or not isinstance(action_repeat, (int, np.integer)) or action_repeat < 1:
            raise ValueError(f"action_repeat must be an integer >= 1, got {action_repeat!r}")
        self.scale = as_scalar(scale, "scale", low=0.0, low_inclusive=False)
        self.target_scale = as_scalar(target_scale, "target_scale", low=0.0, high=1.0, low_inclusive=False)
        self.mode = mode
        self.action_repeat = int(action_repeat)
        if base_kwargs is not None and not isinstance(base_kwargs, dict):
            raise ValueError(f"base_kwargs must be a dict of controller options, got {base_kwargs!r}")
        self._base_name: str | None = None
        self._base_kwargs = dict(base_kwargs or {})
        if isinstance(base, AnalyticController):
            if base_kwargs or base_randomization:
                raise ValueError("base_kwargs and base_randomization apply only when base is a controller name")
            base.check_env(env)
            self.base = base
        elif base is None or base == "none":
            if base_kwargs or base_randomization:
                raise ValueError("base_kwargs and base_randomization need a base controller")
            self.base = None
        elif isinstance(base, str):
            self._base_name = base
            self.base = make_controller(base, env, **self._base_kwargs)
        else:
            raise ValueError(f"base must be a controller name, a controller or 'none', got {base!r}")
        if self.base is None and mode in _BASE_MODES:
            raise ValueError(f"mode {mode!r} acts through a base controller; base='none' takes 'torque' or 'nullspace'")
        self.base_randomization = _check_randomization(base_randomization, self._base_kwargs)
        self._rng = np.random.default_rng()
        self._plant = env.unwrapped
        self._high = self._plant.torque_limit  # float64, as the plant clips
        self._low = -self._high
        self._h_d_index = self._plant.obs_slices["H_d"].start
        n = self._plant.action_space.shape[0]
        size = {"torque": n, "nullspace": 1, "link": n, "link_target": n + 1, "push": 1}[mode]
        self.action_space = spaces.Box(-1.0, 1.0, shape=(size,), dtype=np.float32)
        self._obs: np.ndarray | None = None
        self._q_slice = self._plant.obs_slices["q"]

    @property
    def episode_steps(self) -> int:
        """Agent steps of one episode."""
        return math.ceil(self._plant.episode_steps / self.action_repeat)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset the plant and the base controller (drawing its randomized options first);
        ``options["base_state"]`` (a :meth:`base_state_dict`) then restores the base
        controller's internal state, the other options go to the plant. ``info["base_kwargs"]``
        holds the options drawn."""
        options = dict(options or {})
        base_state = options.pop("base_state", None)
        if base_state is not None and self.base is None:
            raise ValueError("options['base_state'] needs a base controller")
        if seed is not None:
            self._rng = np.random.default_rng([seed, 0x5EED])
        obs, info = self.env.reset(seed=seed, options=options or None)
        if self.base_randomization:
            drawn = {k: float(self._rng.uniform(lo, hi)) for k, (lo, hi) in self.base_randomization.items()}
            self.base = make_controller(self._base_name, self.env, **{**self._base_kwargs, **drawn})
            info = dict(info, base_kwargs=drawn)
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
        """scale · r(a) [N m] for the measured state in ``obs``: added to the motor torques
        (``torque``, ``nullspace``, ``push``) or to the base's link torque (``link``,
        ``link_target``)."""
        if self.mode in _NULLSPACE_MODES:
            push = float(action[-1])
            if self.mode == "push":
                push *= self._push_gate(obs)
            n_row = self._plant.task.nullspace.projector(obs[self._q_slice])
            return (self.scale * push) * n_row
        return self.scale * action[:len(self._high)]

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"residual action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"residual action contains NaN or inf: {a.tolist()}")
        a = np.clip(a, -1.0, 1.0)
        through_base = self.mode in _LINK_MODES
        target = 1.0 + self.target_scale * float(a[-1]) if self.mode == "link_target" else None
        total, sq, work, peak = 0.0, 0.0, 0.0, 0.0
        dt = self._plant.dt
        for _ in range(self.action_repeat):
            try:
                u_res = self.residual_torque(a, self._obs)
                u_base = self._base_torque(u_res if through_base else None, target)
                u = u_base if through_base else u_base + u_res
            except (ConstrainedMinimumError, ValueError) as err:
                return self._base_failed(err)
            u = np.minimum(np.maximum(u, self._low), self._high)
            if self.base is not None and not through_base:
                self.base.command_sent(u)  # an adapting base balances the energy with the torque sent
            obs, reward, terminated, truncated, info = self.env.step(u)
            total += float(reward)
            self._obs = obs
            applied = self._plant.data.ctrl  # clipped, and delayed under an actuation delay
            sq += float(applied.dot(applied)) * dt
            work += max(0.0, info["motor_power"]) * dt
            peak = max(peak, float(np.abs(applied).max()))
            if terminated or truncated:
                break
        # effort over every tick of the agent step: a record taken once per agent step would miss the peaks
        info = dict(info, base_torque=u_base, residual_torque=u_res, held_torque_sq_integral=sq,
                    held_motor_work_pos=work, held_peak_torque=peak)
        return obs, total, terminated, truncated, info

    def _base_torque(self, link_torque: np.ndarray | None, target: float | None) -> np.ndarray:
        if self.base is None:
            return np.zeros_like(self._high)
        obs = self._obs
        if target is not None:
            obs = obs.copy()
            obs[self._h_d_index] *= target
        return self.base.act(obs, link_torque=link_torque)

    def _push_gate(self, obs: np.ndarray) -> float:
        """g of ``push`` (module docstring) at the energy the base's model assigns to the
        measured state in ``obs``; 0 for H_d ≤ 0 (no cycle to restart)."""
        h_d = float(obs[self._h_d_index])
        if h_d <= 0.0:
            return 0.0
        start, full = PUSH_GATE
        deficit = 1.0 - self.base.energy_estimate(obs) / h_d
        return min(max((deficit - start) / (full - start), 0.0), 1.0)

    def _base_failed(self, err: Exception):
        # the plant's own diverged-step info, so every key is there (NaN where no value exists)
        info = self._plant._diverged_info(f"diverged: base controller failed at t={self._plant.time:.4f} s: {err}")
        nan = float("nan")
        info.update(base_torque=np.full_like(self._high, nan), residual_torque=np.full_like(self._high, nan),
                    held_torque_sq_integral=nan, held_motor_work_pos=nan, held_peak_torque=nan)
        self._plant._needs_reset = True
        return self._obs.copy(), 0.0, False, True, info


def _check_randomization(spec: dict[str, Any] | None, fixed: dict[str, Any]) -> dict[str, tuple[float, float]]:
    """``base_randomization`` as name -> (low, high), or ValueError naming what is wrong."""
    if spec is None:
        return {}
    if not isinstance(spec, dict):
        raise ValueError(f"base_randomization must be a dict of option -> [low, high], got {spec!r}")
    out = {}
    for name, bounds in spec.items():
        if name in fixed:
            raise ValueError(f"base_randomization: {name!r} is also fixed in base_kwargs")
        if not isinstance(bounds, (list, tuple)) or len(bounds) != 2:
            raise ValueError(f"base_randomization[{name!r}] must be [low, high], got {bounds!r}")
        low = as_scalar(bounds[0], f"base_randomization[{name!r}] low")
        high = as_scalar(bounds[1], f"base_randomization[{name!r}] high", low=low)
        out[name] = (low, high)
    return out


class TaskFeatures(gym.Wrapper):
    """Observation = [measured plant state, H_d, H̃, x, ẋ, v, H̃_base] (+ the base's state).

    H̃ = H − H_d, x, ẋ and v are computed from the measured state in the observation (with
    its noise and delay) by the base controller's model, or by the plant's nominal model
    without a base (the model a controller built for the plant has); H̃_base is the base
    controller's own energy error, with its internal state (E(14) with η for elastic-lc).
    Nothing comes from the plant's ``info``: the observation contract of the module docstring.
    ``obs_slices`` of the result names the new parts.

    Args:
        env: an lc_envs environment, possibly wrapped in :class:`ResidualAction`.
        base_state: also append the base controller's internal dynamic state (η, η̇, q̄ of
            elastic-lc; s_d, σ, π̂ of friction-lc; needs a :class:`ResidualAction` with a
            base inside).
    """

    def __init__(self, env: gym.Env, base_state: bool = False):
        super().__init__(env)
        plant = env.unwrapped
        residual = _find_residual(env)
        self._residual = residual if residual is not None and residual.base is not None else None
        if base_state and self._residual is None:
            raise ValueError("base_state=True needs a ResidualAction wrapper with a base controller inside")
        self._base_state = bool(base_state)
        self._plant_task = plant.task
        m = plant.task.constraint.dim
        n_obs = plant.observation_space.shape[0]
        self._h_d_index = plant.obs_slices["H_d"].start
        self._q_slice, self._qdot_slice = plant.obs_slices["q"], plant.obs_slices["qdot"]
        self.obs_slices = dict(plant.obs_slices)
        sizes = [("H_tilde", 1), ("x", m), ("xdot", m), ("v", 1)]
        if self._residual is not None:
            sizes.append(("H_tilde_base", 1))
        if self._base_state:
            sizes.append(("base_state", sum(np.size(v) for v in _public_state(self._residual.base))))
        start = n_obs
        for name, size in sizes:
            self.obs_slices[name] = slice(start, start + size)
            start += size
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(start,), dtype=np.float64)

    def _features(self, obs: np.ndarray) -> np.ndarray:
        base = None if self._residual is None else self._residual.base  # drawn anew at each reset
        task = self._plant_task if base is None else base.task
        h, x, xdot, v = task.terms(obs[self._q_slice], obs[self._qdot_slice])
        h_d = obs[self._h_d_index]
        parts = [obs, [h - h_d], x, xdot, [v]]
        if base is not None:
            parts.append([base.energy_estimate(obs) - h_d])
            if self._base_state:
                parts += [np.ravel(v) for v in _public_state(base)]
        return np.concatenate(parts).astype(np.float64)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._last = self._features(obs)
        return self._last, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if info["diverged"]:  # the plant repeats its last valid observation: so do the features
            return self._last.copy(), reward, terminated, truncated, info
        self._last = self._features(obs)
        return self._last, reward, terminated, truncated, info


class ZeroResidual:
    """The residual action a ≡ 0 as a policy (``reset(obs)``, ``act(obs)``), for a residual
    environment: the base controller alone."""

    name = "zero-residual"

    def __init__(self, env: gym.Env):
        if _find_residual(env) is None:
            raise ValueError(f"{self.name} acts in a residual environment (ResidualAction inside), not in {env}")
        self._action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)

    def reset(self, obs: np.ndarray) -> None:
        """Nothing to reset: the policy has no state."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self._action.copy()

    def state_dict(self) -> dict[str, np.ndarray]:
        """No internal state (the return maps of :mod:`eval.floquet` save and restore it)."""
        return {}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Nothing to restore."""


def _public_state(base: AnalyticController) -> list[np.ndarray]:
    # the controller's dynamic state (η, η̇, q̄; s_d, σ, π̂), without the solver and
    # difference memories (underscored: warm starts, previous-tick values, NaN before the first)
    return [v for k, v in base.state_dict().items() if not k.startswith("_")]


def _find_residual(env: gym.Env) -> ResidualAction | None:
    while isinstance(env, gym.Wrapper):
        if isinstance(env, ResidualAction):
            return env
        env = env.env
    return None


#: ResidualAction's keyword options, passed on as given
_WRAPPER_OPTIONS = ("base_kwargs", "target_scale", "base_randomization")
_WRAPPER_KEYS = ("base", "scale", "mode", "action_repeat", "base_state", *_WRAPPER_OPTIONS)
#: the residual ids' defaults, sized for learning: 10 s episodes from seeded random starts,
#: the agent acting every 10 control ticks (100 Hz): 1000 agent steps per episode
RESIDUAL_DEFAULTS = {"episode_seconds": 10.0, "initial_state": "random", "action_repeat": 10}


def make_residual_env(plant_id: str, **kwargs: Any) -> gym.Env:
    """``TaskFeatures(ResidualAction(gym.make(plant_id, **env_kwargs)))``.

    Keywords: ``base`` (controller name, default the plant's analytic controller; ``"none"``
    for learning from scratch), ``scale`` [N m] (default per plant and mode; without a base,
    the motor torque limit), ``mode``, ``action_repeat``, ``base_kwargs``, ``base_state``,
    ``target_scale``, ``base_randomization`` (see :class:`ResidualAction`); every other
    keyword goes to the plant (see its environment). Defaults that differ from the plant's:
    :data:`RESIDUAL_DEFAULTS`.
    """
    defaults = RESIDUAL_BASES[plant_id]
    kwargs = {**RESIDUAL_DEFAULTS, **kwargs}
    wrapper = {k: kwargs.pop(k) for k in list(kwargs) if k in _WRAPPER_KEYS}
    mode = wrapper.get("mode", "torque")
    if not isinstance(mode, str) or mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    base = wrapper.get("base", defaults["base"])
    # the outer gym.make checks the wrapped env and applies the residual id's TimeLimit
    plant = make_env(plant_id, disable_env_checker=True, **kwargs)
    if "scale" in wrapper:
        scale = wrapper["scale"]
    elif base in (None, "none"):
        scale = float(np.max(plant.unwrapped.torque_limit))
    else:
        scale = defaults["scale"][mode]
    # the options not given keep ResidualAction's own defaults
    options = {k: wrapper[k] for k in _WRAPPER_OPTIONS if k in wrapper}
    env = ResidualAction(plant, base, scale, mode=mode, action_repeat=wrapper["action_repeat"], **options)
    check_episode_steps(residual_id(plant_id), env.episode_steps)
    return TaskFeatures(env, base_state=bool(wrapper.get("base_state", False)))
