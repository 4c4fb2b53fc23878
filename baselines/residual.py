"""Residual reinforcement learning on top of the analytic controllers: :class:`ResidualEnv`.

A residual environment holds a plant (``.plant``, an lc_envs environment) and an analytic
base controller (``.base``); the agent's action a ∈ [−1, 1]ᵏ corrects the base in one of the
ways of :mod:`baselines.residual_modes` (``.mode``). It is a ``gym.Env`` of its own, so
``env.unwrapped`` is what the agent sees and both env checkers check it.

- Action: ``Box(-1, 1, (k,), float32)``, k set by the mode. The base runs at every control
  tick; with ``action_repeat=k`` the action is held for k ticks and their rewards are summed:
  the motion is the same as at ``action_repeat=1`` with the action held by the caller for k
  steps. ``a = 0`` reproduces the base controller bit for bit.
- Observation: ``[measured plant state, H_d, H̃, x, ẋ, v, H̃_base]`` (+ the base's internal
  state with ``base_state=True``, + the mode's features), named by ``obs_slices``. H̃ =
  H − H_d, x, ẋ and v are computed from the measured state (with the plant's noise and
  delay) by the base controller's model, or by the model of the plant's description without a
  base (the model a controller built for the plant has, :attr:`ResidualEnv.model_task`);
  H̃_base is the base's own energy error, with its internal state (E(14) with η for elastic-lc).
- Reward: the plant's, summed over the held ticks; ``info`` is the last tick's, with the
  effort integrals summed over the held ticks and the peak their maximum, and
  ``base_torque``, ``residual_torque`` [N m].
- A base that corrects its own model (``base="friction-lc+adaptation"`` and the like,
  :mod:`baselines.adaptation`) adapts from the measured motion at every control tick, under
  the residual as without it. ``base_randomization`` draws base options anew at every reset
  (domain randomization over the base's model error, from a generator seeded by
  ``reset(seed=...)``); ``plant_randomization`` draws plant options anew at every reset and
  rebuilds the plant with them (domain randomization over the plant itself, which no
  controller's model knows: a payload, spring or motor errors, friction; the base is rebuilt
  on the new plant, from the plant's description as ever). A base that fails (no constrained minimum, non-finite torques) ends
  the episode with ``truncated=True`` and the reason in ``info``.
- ``rule`` and ``gate`` (:mod:`baselines.supervision`): the action applied is the blend
  (1 − g) a_rule + g a_agent of a hand-written rule of the mode and the agent's, with a gate g
  that opens only where the base's model measures a steady constraint error, so that the
  design is the rule wherever the base holds its model's submanifold.

**The observation contract.** What the agent observes is the measured plant state (with the
plant's noise and delay), H_d, and what the base, the features and the mode compute from it
with their own models: nothing of the plant's ``info``. The exact plant quantities in
``info`` (H, x, ẋ, v of the true state) are for the training reward and the metrics only
(``tests/test_observation_contract.py``).

:func:`make_residual_env` is the entry point of the registered residual ids
(``lc_envs/ElasticArmResidual-v0``, ``lc_envs/FrictionArmResidual-v0``: each plant with the
base its declaration names). :class:`ZeroResidual` is the policy a ≡ 0 (the base alone).

>>> import gymnasium as gym, lc_envs
>>> env = gym.make("lc_envs/FrictionArmResidual-v0", mode="push")
>>> env.unwrapped.observation_space.shape, env.unwrapped.action_space.shape
((26,), (1,))
>>> env.unwrapped.plant.observation_space.shape, env.unwrapped.base.name
((13,), 'friction-lc')
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from baselines.policy import AnalyticController
from baselines.protocol import check_unwrapped_spaces
from baselines.registry import make_controller
from baselines.residual_modes import ResidualMode, make_mode
from baselines.supervision import Supervision, check_gate_signal
from lc_envs.constrained_minimum import ConstrainedMinimumError
from lc_envs.registration import PLANTS, check_episode_steps, make_env
from lc_envs.validation import as_scalar, as_vector

__all__ = ["RESIDUAL_DEFAULTS", "ResidualEnv", "ZeroResidual", "draw_plant_options", "make_residual_env"]

#: the effort keys of a plant's info that a held action sums over its ticks (the peak: maximum)
_SUMMED = ("torque_sq_integral", "motor_work_pos")


class ResidualEnv(gym.Env):
    """An analytic base controller corrected by the agent's action (see the module docstring).

    Args:
        plant: an lc_envs plant environment (made by ``gym.make``, possibly wrapped).
        base: registry name of the base controller (``"friction-lc+adaptation"`` and the like
            included), a controller instance, or ``"none"`` (no base: u = scale · a,
            reinforcement learning from scratch; modes without ``needs_base`` only).
        scale: residual torque at |a| = 1 [N m] (> 0).
        mode: a mode name of :data:`~baselines.residual_modes.MODES` or a
            :class:`~baselines.residual_modes.ResidualMode` instance.
        action_repeat: control ticks per agent step (the residual is held, the base is not).
        base_kwargs: options for the base controller (:func:`baselines.make_controller`).
        base_randomization: base options drawn uniformly at each reset, name -> (low, high),
            e.g. ``{"model_mass_scale": (0.85, 1.15)}`` (needs a base given by name).
        base_state: also observe the base controller's internal dynamic state (η, η̇, q̄ of
            elastic-lc; s_d, σ, π̂ of friction-lc).
        mode_kwargs: options of a mode given by name (e.g. ``{"target_scale": 0.3}``).
        plant_randomization: plant options drawn uniformly at each reset, name -> (low, high):
            a scalar plant option of the plant (``mass_scale``, ``stiffness_scale``, ...), or
            ``payload_mass`` [kg] and ``payload_offset`` ([[x, y, z] low, [x, y, z] high] m)
            for a payload (:func:`draw_plant_options`); needs ``plant_factory``.
        plant_factory: builds the plant with extra keywords (``plant_factory(**drawn)``); the
            residual ids pass one.
        rule: a hand-written rule of the mode (:data:`baselines.rules.RULES`) acting beside the
            agent (:mod:`baselines.supervision`), or None.
        gate: (low, high) of the gate's signal, where the agent's action starts to act and where
            it acts fully (:mod:`baselines.supervision`), or None.
        gate_signal: what the gate reads: ``"constraint"``, the base's filtered constraint error
            (the default), or ``"misfit"``, the misfit of the base's model adaptation.
    """

    def __init__(self, plant: gym.Env, base: Any, scale: float, mode: str | ResidualMode = "torque",
                 action_repeat: int = 1, base_kwargs: dict[str, Any] | None = None,
                 base_randomization: dict[str, Any] | None = None, base_state: bool = False,
                 mode_kwargs: dict[str, Any] | None = None, plant_randomization: dict[str, Any] | None = None,
                 plant_factory: Callable[..., gym.Env] | None = None, rule: str | None = None,
                 gate: tuple[float, float] | None = None, gate_signal: str = "constraint"):
        check_unwrapped_spaces(plant, "ResidualEnv")  # it sends the plant torques in N m
        self._plant_env = plant
        self.plant = plant.unwrapped.plant
        self.plant_randomization = _check_plant_randomization(plant_randomization, self.plant, plant_factory)
        self._plant_factory = plant_factory
        self.mode = make_mode(mode, **(mode_kwargs or {}))
        if isinstance(action_repeat, bool) or not isinstance(action_repeat, (int, np.integer)) or action_repeat < 1:
            raise ValueError(f"action_repeat must be an integer >= 1, got {action_repeat!r}")
        self.scale = as_scalar(scale, "scale", low=0.0, low_inclusive=False)
        self.action_repeat = int(action_repeat)
        self._base_name, self._base_kwargs = None, {}
        self.base = self._make_base(base, base_kwargs, base_randomization)
        if self.base is None and self.mode.needs_base:
            raise ValueError(f"mode {self.mode.name!r} acts through a base controller; base='none' takes "
                             "'torque' or 'nullspace'")
        if not isinstance(base_state, (bool, np.bool_)):
            raise ValueError(f"base_state must be true or false, got {base_state!r}")
        if base_state and self.base is None:
            raise ValueError("base_state=True needs a base controller")
        if self.plant_randomization and self.base is not None and self._base_name is None:
            raise ValueError("plant_randomization rebuilds the base on each new plant: give the base by name")
        self.base_randomization = _check_randomization(base_randomization, self._base_kwargs)
        self._base_state = bool(base_state)
        self._rng = np.random.default_rng()
        self.mode.bind(self, self.scale)
        self._high = self.plant.torque_limit  # float64, as the plant clips
        self._low = -self._high
        self._through_base = self.mode.acts_on == "link"
        self.metadata = self.plant.metadata
        self.render_mode = self.plant.render_mode
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self.mode.action_size(),), dtype=np.float32)
        plant_slices = self.plant.obs_slices  # read once: the features are computed at every agent step
        self._q_slice, self._qdot_slice = plant_slices["q"], plant_slices["qdot"]
        self._h_d_index = plant_slices["H_d"].start
        self.obs_slices = self._feature_slices()
        size = max(s.stop for s in self.obs_slices.values())
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64)
        self.supervision = None
        if rule is not None or gate is not None:
            if self.base is None:
                raise ValueError("rule and gate act on a base controller's view; base='none' takes neither")
            self.supervision = Supervision(self, rule, gate, gate_signal)  # its rule reads the slices above
            for name, n in self.supervision.feature_sizes():
                self.obs_slices[name] = slice(size, size + n)
                size += n
            self.observation_space = spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64)
        else:
            check_gate_signal(gate_signal, gate)  # no gate: only the default signal
        self._obs: np.ndarray | None = None  # the plant's last observation
        self._last = np.zeros(size)

    def _make_base(self, base, base_kwargs, base_randomization) -> AnalyticController | None:
        if base_kwargs is not None and not isinstance(base_kwargs, dict):
            raise ValueError(f"base_kwargs must be a dict of controller options, got {base_kwargs!r}")
        if isinstance(base, AnalyticController):
            if base_kwargs or base_randomization:
                raise ValueError("base_kwargs and base_randomization apply only when base is a controller name")
            base.check_env(self._plant_env)
            return base
        if base is None or base == "none":
            if base_kwargs or base_randomization:
                raise ValueError("base_kwargs and base_randomization need a base controller")
            return None
        if isinstance(base, str):
            self._base_name, self._base_kwargs = base, dict(base_kwargs or {})
            return make_controller(base, self._plant_env, **self._base_kwargs)
        raise ValueError(f"base must be a controller name, a controller or 'none', got {base!r}")

    def _feature_slices(self) -> dict[str, slice]:
        slices = dict(self.plant.obs_slices)
        m = self.plant.task.constraint.dim
        sizes = [("H_tilde", 1), ("x", m), ("xdot", m), ("v", 1)]
        if self.base is not None:
            sizes.append(("H_tilde_base", 1))
        if self._base_state:
            sizes.append(("base_state", sum(np.size(v) for v in _public_state(self.base))))
        sizes += self.mode.feature_sizes()
        start = self.plant.observation_space.shape[0]
        for name, size in sizes:
            slices[name] = slice(start, start + size)
            start += size
        return slices

    @property
    def dt(self) -> float:
        """The agent's period [s]: ``action_repeat`` control periods of the plant."""
        return self.action_repeat * self.plant.control_dt

    @property
    def episode_steps(self) -> int:
        """Agent steps of one episode."""
        return math.ceil(self.plant.episode_steps / self.action_repeat)

    # --- Gymnasium API ----------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset the plant and the base controller (drawing its randomized options first);
        ``options["base_state"]`` (a :meth:`base_state_dict`) then restores the base
        controller's internal state and ``options["supervision_state"]`` (a
        :meth:`supervision_state_dict`) the rule's and the gate's; the other options go to the
        plant. ``info["base_kwargs"]`` holds the options drawn."""
        super().reset(seed=seed)
        options = dict(options or {})
        base_state = options.pop("base_state", None)
        if base_state is not None and self.base is None:
            raise ValueError("options['base_state'] needs a base controller")
        supervision_state = options.pop("supervision_state", None)
        if supervision_state is not None and self.supervision is None:
            raise ValueError("options['supervision_state'] needs a rule or a gate")
        if seed is not None:
            self._rng = np.random.default_rng([seed, 0x5EED])
        if self.plant_randomization:
            plant_drawn = draw_plant_options(self.plant_randomization, self._rng)
            self._plant_env.close()
            self._plant_env = self._plant_factory(**plant_drawn)
            self.plant = self._plant_env.unwrapped.plant
            self.mode.bind(self, self.scale)
            if self.base is not None and not self.base_randomization:
                self.base = make_controller(self._base_name, self._plant_env, **self._base_kwargs)
            if seed is None:  # a new plant has no generator of its own yet: give it one
                seed = int(self._rng.integers(2**63))
        obs, info = self._plant_env.reset(seed=seed, options=options or None)
        if self.plant_randomization:
            info = dict(info, plant_kwargs=plant_drawn)
        if self.base_randomization:
            drawn = {k: float(self._rng.uniform(lo, hi)) for k, (lo, hi) in self.base_randomization.items()}
            self.base = make_controller(self._base_name, self._plant_env, **{**self._base_kwargs, **drawn})
            info = dict(info, base_kwargs=drawn)
        if self.base is not None:
            self.base.reset(obs)
            if base_state is not None:
                self.base.load_state_dict(base_state)
        self._obs = obs
        self._last = self._features(obs)
        if supervision_state is not None:
            self.supervision.load_state_dict(supervision_state)
            entries = self.supervision.entries()
            self._last = np.concatenate([self._last[:-entries.size], entries])
        return self._last, info

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"residual action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"residual action contains NaN or inf: {a.tolist()}")
        a = np.clip(a, -1.0, 1.0)
        if self.supervision is not None:
            a = self.supervision.action(a)
        total, sums, peak, ticks = 0.0, dict.fromkeys(_SUMMED, 0.0), 0.0, 0
        for _ in range(self.action_repeat):
            ticks += 1
            try:
                u_res = self.mode.torque(a, self._obs)
                u_base = self._base_torque(a, u_res if self._through_base else None)
                u = u_base if self._through_base else u_base + u_res
            except (ConstrainedMinimumError, ValueError) as err:
                return self._base_failed(err)
            u = np.minimum(np.maximum(u, self._low), self._high)
            if self.base is not None and not self._through_base:
                self.base.command_sent(u)  # an adapting base balances the energy with the torque sent
            obs, reward, terminated, truncated, info = self._plant_env.step(u)
            total += float(reward)
            self._obs = obs
            for key in _SUMMED:
                sums[key] += info[key]
            peak = max(peak, info["peak_torque"])
            if terminated or truncated:
                break
        # effort over every tick of the agent step: a record taken once per agent step would miss the peaks
        info = dict(info, **sums, peak_torque=peak, base_torque=u_base, residual_torque=u_res)
        if not info["diverged"]:  # a diverged plant repeats its last valid observation: so do the features
            self._last = self._features(obs, ticks)
        return self._last.copy(), total, terminated, truncated, info

    def render(self):
        return self.plant.render()

    def close(self):
        self._plant_env.close()

    def base_state_dict(self) -> dict[str, np.ndarray] | None:
        """A copy of the base controller's internal state (None without a base)."""
        return None if self.base is None else self.base.state_dict()

    def supervision_state_dict(self) -> dict[str, np.ndarray] | None:
        """A copy of the rule's and the gate's state (None without either)."""
        return None if self.supervision is None else self.supervision.state_dict()

    # --- internals --------------------------------------------------------------------------

    def _base_torque(self, a: np.ndarray, link_torque: np.ndarray | None) -> np.ndarray:
        if self.base is None:
            return np.zeros_like(self._high)
        return self.base.act(self.mode.base_observation(a, self._obs), link_torque=link_torque)

    @property
    def model_task(self):
        """The task as the policy's side sees it: the base's model's view (its current model,
        adapted or drawn), or the plant's description's without a base (never the plant's exact
        task, which is for the reward and the metrics)."""
        return self.plant.nominal.task if self.base is None else self.base.task

    def _features(self, obs: np.ndarray, ticks: int | None = None) -> np.ndarray:
        """The observation at the plant's ``obs``, ``ticks`` control ticks after the last (None: at reset)."""
        base = self.base  # drawn anew at each reset
        h, x, xdot, v = self.model_task.terms(obs[self._q_slice], obs[self._qdot_slice])
        h_d = obs[self._h_d_index]
        parts = [obs, [h - h_d], x, xdot, [v]]
        if base is not None:
            parts.append([base.energy_estimate(obs) - h_d])
            if self._base_state:
                parts += [np.ravel(v) for v in _public_state(base)]
        parts += self.mode.features(obs)
        features = np.concatenate(parts).astype(np.float64)
        if self.supervision is None:
            return features
        # the rule and the gate read the features above; once per observation, as a policy acts
        entries = self.supervision.reset(features) if ticks is None else self.supervision.observe(features, ticks)
        return np.concatenate([features, entries])

    def _base_failed(self, err: Exception):
        info = self.plant.end_episode(f"diverged: base controller failed at t={self.plant.time:.4f} s: {err}")
        nan = np.full_like(self._high, float("nan"))
        info.update(base_torque=nan, residual_torque=nan.copy())
        return self._last.copy(), 0.0, False, True, info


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


#: the randomization names that make a payload (the other names are scalar plant options)
_PAYLOAD_NAMES = ("payload_mass", "payload_offset")


def _check_plant_randomization(spec: dict[str, Any] | None, plant, factory) -> dict[str, tuple[Any, Any]]:
    """``plant_randomization`` as name -> (low, high), or ValueError naming what is wrong."""
    if spec is None:
        return {}
    if not isinstance(spec, dict):
        raise ValueError(f"plant_randomization must be a dict of plant option -> [low, high], got {spec!r}")
    if spec and factory is None:
        raise ValueError("plant_randomization needs a plant_factory (the residual ids pass one)")
    scalars = [name for name in plant.plant_options if name not in ("payload", "com_offset")]
    out = {}
    for name, bounds in spec.items():
        if not isinstance(bounds, (list, tuple)) or len(bounds) != 2:
            raise ValueError(f"plant_randomization[{name!r}] must be [low, high], got {bounds!r}")
        if name == "payload_offset":
            low = as_vector(bounds[0], 3, "plant_randomization['payload_offset'] low [m]", low=-2.0, high=2.0)
            high = as_vector(bounds[1], 3, "plant_randomization['payload_offset'] high [m]", low=-2.0, high=2.0)
            if np.any(high < low):
                raise ValueError(f"plant_randomization['payload_offset']: high must be >= low, got {bounds!r}")
        elif name == "payload_mass" or name in scalars:
            low = as_scalar(bounds[0], f"plant_randomization[{name!r}] low", low=0.0)
            high = as_scalar(bounds[1], f"plant_randomization[{name!r}] high", low=low)
        else:
            raise ValueError(f"plant_randomization: {name!r} is not a randomizable plant option of "
                             f"{type(plant).__name__}; accepted: {', '.join([*scalars, *_PAYLOAD_NAMES])}")
        out[name] = (low, high)
    if "payload_offset" in out and "payload_mass" not in out:
        raise ValueError("plant_randomization: payload_offset needs payload_mass")
    return out


def draw_plant_options(spec: dict[str, tuple[Any, Any]], rng: np.random.Generator) -> dict[str, Any]:
    """Plant keywords drawn uniformly from a checked ``plant_randomization`` (``payload_mass`` and
    ``payload_offset`` become one ``payload``)."""
    out: dict[str, Any] = {}
    for name, (low, high) in spec.items():
        value = rng.uniform(low, high)
        if name in _PAYLOAD_NAMES:
            out.setdefault("payload", {})[name.split("_")[1]] = np.asarray(value).tolist()
        else:
            out[name] = float(value)
    return out


def _public_state(base: AnalyticController) -> list[np.ndarray]:
    # the controller's dynamic state (η, η̇, q̄; s_d, σ, π̂), without the solver and
    # difference memories (underscored: warm starts, previous-tick values, NaN before the first)
    return [v for k, v in base.state_dict().items() if not k.startswith("_")]


class ZeroResidual:
    """The residual action a ≡ 0 as a policy, for a residual environment: the base alone."""

    name = "zero-residual"

    def __init__(self, env: gym.Env):
        self.check_env(env)
        self._action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)

    def check_env(self, env: gym.Env) -> None:
        """Raise ValueError unless ``env`` is a residual environment."""
        if not isinstance(env.unwrapped, ResidualEnv):
            raise ValueError(f"{self.name} acts in a residual environment (a ResidualEnv), not in {env}")
        check_unwrapped_spaces(env, self.name)

    def reset(self, obs: np.ndarray) -> None:
        """Nothing to reset: the policy has no state."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self._action.copy()

    def state_dict(self) -> dict[str, np.ndarray]:
        """No internal state (the return maps of :mod:`eval.floquet` save and restore it)."""
        return {}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Nothing to restore."""


#: ResidualEnv's keywords (every other keyword of a residual id goes to the plant)
RESIDUAL_KEYS = ("base", "scale", "mode", "action_repeat", "base_kwargs", "base_state", "base_randomization",
                 "mode_kwargs", "plant_randomization", "rule", "gate", "gate_signal")
#: the residual ids' defaults, sized for learning: 10 s episodes from seeded random starts,
#: the agent acting every 10 control ticks (100 Hz): 1000 agent steps per episode
RESIDUAL_DEFAULTS = {"episode_seconds": 10.0, "initial_state": "random", "action_repeat": 10}


def make_residual_env(plant_id: str, /, **kwargs: Any) -> ResidualEnv:
    """The entry point of a plant's residual id: ``ResidualEnv(gym.make(plant_id, **plant_kwargs), ...)``.

    Keywords: ``base`` (controller name, default the plant's ``residual_base``; ``"none"``
    for learning from scratch), ``scale`` [N m] (default the plant's ``residual_scale`` where
    the mode acts; without a base, the motor torque limit), ``mode``, ``mode_kwargs``,
    ``action_repeat``, ``base_kwargs``, ``base_state``, ``base_randomization``,
    ``plant_randomization``, ``rule``, ``gate``, ``gate_signal`` (see :class:`ResidualEnv`); every other keyword goes
    to the plant (see its environment).
    Defaults that differ from the plant's: :data:`RESIDUAL_DEFAULTS`.
    """
    declaration = PLANTS[plant_id]
    kwargs = {**RESIDUAL_DEFAULTS, **kwargs}
    options = {k: kwargs.pop(k) for k in list(kwargs) if k in RESIDUAL_KEYS}
    mode = make_mode(options.pop("mode", "torque"), **(options.pop("mode_kwargs", None) or {}))
    base = options.pop("base", declaration.residual_base)
    # the outer gym.make checks the residual environment and applies the residual id's TimeLimit
    plant = make_env(plant_id, disable_env_checker=True, **kwargs).unwrapped
    if "scale" in options:
        scale = options.pop("scale")
    elif base in (None, "none"):
        scale = float(np.max(plant.torque_limit))
    else:
        scale = declaration.residual_scale[mode.acts_on]
    randomized = sorted(set(options.get("plant_randomization") or ()) & {*kwargs, *(("payload_mass", "payload_offset")
                                                                                   if "payload" in kwargs else ())})
    if randomized:
        raise ValueError(f"plant_randomization draws {', '.join(randomized)}, which the keywords also fix")
    factory = functools.partial(make_env, plant_id, disable_env_checker=True, **kwargs)
    env = ResidualEnv(plant, base, scale, mode=mode, plant_factory=factory, **options)
    check_episode_steps(declaration.residual_id, env.episode_steps, declaration.residual_max_episode_steps)
    return env
