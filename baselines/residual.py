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
  - ``"model"``: one entry, the rate of a correction w ∈ [−1, 1] of the masses of the
    base's model, s → s (1 + model_scale · w), with ẇ = model_rate · a (w = 0 at reset; the
    observation holds w). The base's law (torque and internal state) is evaluated with its
    model and with the model at s (1 ± model_scale), and interpolated linearly in w. A wrong
    mass model is an error in every model-dependent term at once (gravity, inertia, the
    energy the base regulates); this residual corrects them together, and nothing else. The
    agent sets a rate, not w itself: the error is a constant of the episode that no single
    observation reveals, while its effects (the energy and constraint offsets) are visible,
    so a memoryless policy can act as a learned adaptation law, integrating them into w.
  - ``"model_nullspace"``: ``"model"`` plus a second entry, a generalized force
    scale · a[1] Nᵀ along the nullspace direction as in ``"nullspace"``. A model correction
    acts through the base's law, and a base whose energy loop works through the motion (the
    pumping torque of the rigid designs is proportional to v) exerts nothing on an arm that
    friction holds at rest: no model corrects that. The nullspace force restarts it, without
    touching the constraint.
  - ``"model_adaptive"``: the model correction of ``"model"``, moved by an adaptation law
    whose gain the agent sets: ẇ = −γ (1 + a) (H_w − H) S / (S² + (model_scale H_d)²), with
    γ = model_gain, H_w the corrected model's energy of the plant state and S = ∂H_w/∂w
    (:meth:`ResidualAction.model_energy`); no adaptation while H_d ≤ 0. The law descends
    ½ (H_w − H)², normalized: where H_w is linear in w, H_w − H = S (w − w*) with w* the
    correction that makes the model right, and w − w* decays at the rate γ (1 + a) S² / (S² +
    (model_scale H_d)²) ≤ 2γ, whatever the energy (for a uniform mass error H_w is linear in
    w on FrictionArm, and on ElasticArm up to its U(q̄), which moves with the masses). a = −1
    is the base alone, a = 0 the law at gain γ, a = 1 at 2γ. Where the model is right, H_w =
    H at w = 0 and w stays 0 whatever the agent does: the base, bit for bit.
  - ``"model_adaptive_nullspace"``: ``"model_adaptive"`` plus the nullspace force of
    ``"model_nullspace"``, scale · g(H) a[1] Nᵀ, gated by the plant's energy deficit:
    g = 0 while H ≥ 0.9 H_d, 1 at H ≤ 0.7 H_d, linear in between (:data:`PUSH_GATE`). The
    force is there to restart and recover an arm that friction has slowed or stopped; on
    the cycle the base with its adaptation law is exact, and any force is an error (a
    policy's output is never exactly zero, and one that pushed on the cycle cost friction-lc
    3-6× its precision).

  The base runs at every control tick; with ``action_repeat=k`` the residual is held for k
  ticks and their rewards are summed: the motion is the same as at ``action_repeat=1`` with
  the action held by the caller for k steps (the model correction too moves at every tick).
  ``a = 0`` reproduces the base controller bit for bit (in the adaptive modes: ``a[0] = −1``,
  or every ``a[0]`` where the base's model is right, with ``model_adaptive_nullspace``'s
  force gated off). ``base_randomization`` draws base options anew at every reset (domain
  randomization over the base's model error, from a generator seeded by
  ``reset(seed=...)``). A base that fails (no constrained minimum, non-finite torques) ends
  the episode with ``truncated=True`` and the reason in ``info``.
- :class:`TaskFeatures`: appends the task features (H̃, x, ẋ, v) to the observation (which
  already holds the plant state and H_d), the base's own energy error (the energy its model
  assigns to the state, minus H_d) and optionally the base controller's internal state.
- :class:`ZeroResidual`: the policy a ≡ 0, for evaluating what a residual environment does
  without an agent (the base alone; in the adaptive modes the base with its adaptation law).
- :func:`make_residual_env`: the registered ``lc_envs/ElasticArmResidual-v0`` and
  ``lc_envs/FrictionArmResidual-v0`` (each plant with its analytic base; the ids are
  registered by :mod:`lc_envs.registration` with a string entry point to this function).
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

__all__ = ["MODEL_MODES", "MODES", "PUSH_GATE", "RESIDUAL_BASES", "RESIDUAL_DEFAULTS", "ResidualAction",
           "TaskFeatures", "ZeroResidual", "make_residual_env"]

#: the residual's action spaces (module docstring)
MODES = ("torque", "nullspace", "link", "link_target", "model", "model_nullspace", "model_adaptive",
         "model_adaptive_nullspace")
_BASE_MODES = ("link", "link_target", "model", "model_nullspace", "model_adaptive", "model_adaptive_nullspace")
#: the modes that correct the base's model masses
MODEL_MODES = ("model", "model_nullspace", "model_adaptive", "model_adaptive_nullspace")
_ADAPTIVE_MODES = ("model_adaptive", "model_adaptive_nullspace")
#: the model modes that add a nullspace force of their own
_PUSH_MODES = ("model_nullspace", "model_adaptive_nullspace")
#: the energy deficits 1 − H/H_d where model_adaptive_nullspace's force starts and reaches its full scale
PUSH_GATE = (0.1, 0.3)

#: default base controller and residual scale [N m] per plant and mode
RESIDUAL_BASES = {
    ELASTIC_ARM: {"base": "elastic-lc", "scale": {"torque": 20.0, "nullspace": 20.0, "link": 5.0, "link_target": 5.0,
                                                  "model": 1.0, "model_nullspace": 20.0, "model_adaptive": 1.0,
                                                  "model_adaptive_nullspace": 20.0}},
    FRICTION_ARM: {"base": "friction-lc", "scale": {"torque": 2.0, "nullspace": 2.0, "link": 2.0, "link_target": 2.0,
                                                    "model": 1.0, "model_nullspace": 2.0, "model_adaptive": 1.0,
                                                    "model_adaptive_nullspace": 2.0}},
}


class ResidualAction(gym.Wrapper):
    """An analytic base controller corrected by the agent's action (see the module docstring).

    Args:
        env: an lc_envs environment.
        base: registry name of the base controller, a controller instance, or ``"none"``
            (no base: u = scale · a, reinforcement learning from scratch; modes ``torque``
            and ``nullspace`` only).
        scale: residual torque at |a| = 1 [N m] (> 0; unused by ``model`` and
            ``model_adaptive``; the nullspace force of ``model_nullspace`` and
            ``model_adaptive_nullspace``).
        mode: one of :data:`MODES`.
        action_repeat: control ticks per agent step (the residual is held, the base is not).
        base_kwargs: options for the base controller (:func:`baselines.make_controller`).
        target_scale: relative shift of the base's energy target at |a[-1]| = 1
            (``link_target``; in (0, 1]).
        model_scale: relative change of the base's model masses at |w| = 1 (the model modes;
            in (0, 0.9]).
        model_rate: rate of the model correction w at |a[0]| = 1 [1/s] (``model`` and
            ``model_nullspace``; > 0).
        model_gain: the adaptation law's gain γ at a[0] = 0 [1/s] (the adaptive modes; > 0).
        base_randomization: base options drawn uniformly at each reset, name -> (low, high),
            e.g. ``{"model_mass_scale": (0.85, 1.15)}`` (needs a base given by name).
    """

    def __init__(self, env: gym.Env, base: Any, scale: float, mode: str = "torque", action_repeat: int = 1,
                 base_kwargs: dict[str, Any] | None = None, target_scale: float = 0.3,
                 base_randomization: dict[str, Any] | None = None, model_scale: float = 0.2,
                 model_rate: float = 1.0, model_gain: float = 5.0):
        super().__init__(env)
        if not isinstance(mode, str) or mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if isinstance(action_repeat, bool) or not isinstance(action_repeat, (int, np.integer)) or action_repeat < 1:
            raise ValueError(f"action_repeat must be an integer >= 1, got {action_repeat!r}")
        self.scale = as_scalar(scale, "scale", low=0.0, low_inclusive=False)
        self.target_scale = as_scalar(target_scale, "target_scale", low=0.0, high=1.0, low_inclusive=False)
        self.model_scale = as_scalar(model_scale, "model_scale", low=0.0, high=0.9, low_inclusive=False)
        self.model_rate = as_scalar(model_rate, "model_rate", low=0.0, low_inclusive=False)
        self.model_gain = as_scalar(model_gain, "model_gain", low=0.0, low_inclusive=False)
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
        if mode in MODEL_MODES and self._base_name is None:
            raise ValueError(f"mode {mode!r} builds the base at other mass scales: give the base by name")
        self._alternates: tuple[AnalyticController, AnalyticController] | None = None
        self.base_randomization = _check_randomization(base_randomization, self._base_kwargs)
        self._rng = np.random.default_rng()
        self._plant = env.unwrapped
        self._high = self._plant.torque_limit  # float64, as the plant clips
        self._low = -self._high
        self._h_d_index = self._plant.obs_slices["H_d"].start
        n = self._plant.action_space.shape[0]
        size = {"torque": n, "nullspace": 1, "link": n, "link_target": n + 1, "model": 1,
                "model_nullspace": 2, "model_adaptive": 1, "model_adaptive_nullspace": 2}[mode]
        self.action_space = spaces.Box(-1.0, 1.0, shape=(size,), dtype=np.float32)
        self._obs: np.ndarray | None = None
        self._w = 0.0
        self._dw = self.model_rate * self._plant.dt  # w per control tick at |a| = 1
        self._h = math.nan  # the plant's energy H at the last observation [J] (the adaptive modes)
        self._q_slice, self._qdot_slice = self._plant.obs_slices["q"], self._plant.obs_slices["qdot"]

    @property
    def model_correction(self) -> float:
        """The model correction w of the model modes (0 in the others)."""
        return self._w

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
        if base_state is not None:
            base_state = dict(base_state)
            self._w = float(base_state.pop("model_correction", 0.0))
        else:
            self._w = 0.0
        if seed is not None:
            self._rng = np.random.default_rng([seed, 0x5EED])
        obs, info = self.env.reset(seed=seed, options=options or None)
        kwargs = self._base_kwargs
        if self.base_randomization:
            drawn = {k: float(self._rng.uniform(lo, hi)) for k, (lo, hi) in self.base_randomization.items()}
            kwargs = {**kwargs, **drawn}
            self.base = make_controller(self._base_name, self.env, **kwargs)
            info = dict(info, base_kwargs=drawn)
        if self.mode in MODEL_MODES and (self._alternates is None or self.base_randomization):
            s = np.asarray(kwargs.get("model_mass_scale", 1.0), dtype=float)
            self._alternates = tuple(
                make_controller(self._base_name, self.env,
                                **{**kwargs, "model_mass_scale": s * (1.0 + sign * self.model_scale)})
                for sign in (-1.0, 1.0))
        if self.base is not None:
            self.base.reset(obs)
            for alternate in self._alternates or ():
                alternate.reset(obs)
            if base_state is not None:
                self.base.load_state_dict(base_state)
        self._obs = obs
        self._h = info["H"]
        return obs, info

    def base_state_dict(self) -> dict[str, np.ndarray] | None:
        """A copy of the base controller's internal state (None without a base), with the
        model correction w in the model modes."""
        if self.base is None:
            return None
        state = self.base.state_dict()
        if self.mode in MODEL_MODES:
            state["model_correction"] = self._w
        return state

    def residual_torque(self, action: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """scale · r(a) [N m] for the plant state in ``obs``: added to the motor torques
        (``torque``, ``nullspace``) or to the base's link torque (``link``, ``link_target``);
        modes ``model`` and ``model_adaptive`` add no torque of their own, ``model_nullspace``
        and ``model_adaptive_nullspace`` their nullspace force (:meth:`step` reports the
        difference the model correction makes as well)."""
        if self.mode == "nullspace" or self.mode in _PUSH_MODES:
            push = float(action[-1])
            if self.mode == "model_adaptive_nullspace":
                push *= self._push_gate(float(obs[self._h_d_index]))
            n_row = self._plant.task.nullspace.projector(obs[self._q_slice])
            return (self.scale * push) * n_row
        if self.mode in MODEL_MODES:
            return np.zeros_like(self._high)
        return self.scale * action[:len(self._high)]

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"residual action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"residual action contains NaN or inf: {a.tolist()}")
        a = np.clip(a, -1.0, 1.0)
        through_base = self.mode in _BASE_MODES
        target = 1.0 + self.target_scale * float(a[-1]) if self.mode == "link_target" else None
        model_mode = self.mode in MODEL_MODES
        adaptive = self.mode in _ADAPTIVE_MODES
        total, sq, work, peak = 0.0, 0.0, 0.0, 0.0
        dt = self._plant.dt
        for _ in range(self.action_repeat):
            try:
                # w moves at every tick: the same motion whether the agent's action is held here or by its caller
                if adaptive:
                    self._adapt(float(a[0]))
                elif model_mode:
                    self._w = min(max(self._w + self._dw * float(a[0]), -1.0), 1.0)
                if model_mode:
                    u_base, u = self._model_torque(self._w)
                    if self.mode in _PUSH_MODES:
                        u = u + self.residual_torque(a, self._obs)
                    u_res = u - u_base
                else:
                    u_res = self.residual_torque(a, self._obs)
                    u_base = self._base_torque(u_res if through_base else None, target)
                    u = u_base if through_base else u_base + u_res
            except (ConstrainedMinimumError, ValueError) as err:
                return self._base_failed(err)
            u = np.minimum(np.maximum(u, self._low), self._high)
            obs, reward, terminated, truncated, info = self.env.step(u)
            total += float(reward)
            self._obs = obs
            self._h = info["H"]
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

    def _model_torque(self, w: float) -> tuple[np.ndarray, np.ndarray]:
        """(the base's torque, the torque of its law with the masses rescaled by 1 + model_scale · w)."""
        state = self.base.state_dict()
        u_base = self.base.act(self._obs)
        # the alternate runs at w = 0 too: model_energy needs its energy on the side w moves to
        alternate = self._alternates[w >= 0.0]
        w = abs(w)
        alternate.load_state_dict(state)
        u_alt = alternate.act(self._obs)
        # the internal state moves as the torque does: linearly between the two laws
        ours, theirs = self.base.state_dict(), alternate.state_dict()
        self.base.load_state_dict({k: ours[k] + w * (theirs[k] - ours[k]) for k in ours})
        return u_base, u_base + w * (u_alt - u_base)

    def model_energy(self, obs: np.ndarray) -> tuple[float, float]:
        """(H_w, ∂H_w/∂w) [J]: the energy H = T + U(q) − U(q̄) that the corrected model assigns to
        the plant state in ``obs`` (interpolated in w as the torque is) and its slope in w, in the
        model modes. Beside the plant's energy H, H_w − H measures what the corrected model still
        gets wrong and the slope says which way w should move: (H_w − H) ∂H_w/∂w is the gradient
        of ½ (H_w − H)² in w. It is the energy of the plant state, not the energy a base
        regulates (elastic-lc's E(14) holds its own η and q̄ too, which differ from the plant's in
        a transient even where the model is right)."""
        q, qdot = obs[self._q_slice], obs[self._qdot_slice]
        h_base = self.base.task.terms(q, qdot)[0]
        side = 1.0 if self._w >= 0.0 else -1.0
        slope = side * (self._alternates[self._w >= 0.0].task.terms(q, qdot)[0] - h_base)
        return h_base + self._w * slope, slope

    def _push_gate(self, h_d: float) -> float:
        """g(H) of ``model_adaptive_nullspace`` (module docstring), at the plant's energy H of the
        last observation; 0 for H_d ≤ 0 (no cycle to restart)."""
        if h_d <= 0.0:
            return 0.0
        start, full = PUSH_GATE
        return min(max((1.0 - self._h / h_d - start) / (full - start), 0.0), 1.0)

    def _adapt(self, a: float) -> None:
        """One control tick of the adaptive modes' law of w (module docstring), explicit Euler."""
        h_d = float(self._obs[self._h_d_index])
        if h_d <= 0.0:  # no cycle, no energy to compare
            return
        h_w, slope = self.model_energy(self._obs)
        floor = self.model_scale * h_d
        rate = -self.model_gain * (1.0 + a) * (h_w - self._h) * slope / (slope * slope + floor * floor)
        self._w = min(max(self._w + rate * self._plant.dt, -1.0), 1.0)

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
    """Observation = [plant state, H_d, H̃, x, ẋ, v, H̃_base (, w, H_w − H, ∂H_w/∂w, (H_w − H) ∂H_w/∂w)]
    (+ the base's state).

    H̃, x, ẋ and v come from the environment's ``info``: exact plant quantities even with
    observation noise. H̃_base is the base controller's own energy error, the energy its
    model assigns to the observed state (with its internal state) minus H_d: under a model
    error the two energy errors differ, and their difference is what the base gets wrong.
    It is there when a :class:`ResidualAction` with a base is inside. In the model modes the
    residual's model correction w follows, with the energy error of the corrected model
    H_w − H, its slope in w (:meth:`ResidualAction.model_energy`) and their product, the
    gradient of ½ (H_w − H)² in w: the direction an adaptation law moves w in, which a small
    network would otherwise have to learn as a product of two inputs. ``obs_slices`` of the
    result names the new parts.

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
        m = plant.task.constraint.dim
        n_obs = plant.observation_space.shape[0]
        self._h_d_index = plant.obs_slices["H_d"].start
        self.obs_slices = dict(plant.obs_slices)
        sizes = [("H_tilde", 1), ("x", m), ("xdot", m), ("v", 1)]
        if self._residual is not None:
            sizes.append(("H_tilde_base", 1))
            if self._residual.mode in MODEL_MODES:
                sizes += [("model_correction", 1), ("H_model_error", 1), ("H_model_slope", 1), ("H_model_gradient", 1)]
        if self._base_state:
            sizes.append(("base_state", sum(np.size(v) for v in _public_state(self._residual.base))))
        start = n_obs
        for name, size in sizes:
            self.obs_slices[name] = slice(start, start + size)
            start += size
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(start,), dtype=np.float64)

    def _features(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        parts = [obs, [info["H_tilde"]], info["x"], info["xdot"], [info["v"]]]
        if self._residual is not None:
            base = self._residual.base  # drawn anew at each reset under base_randomization
            h_base = base.energy_estimate(obs)
            parts.append([h_base - obs[self._h_d_index]])
            if self._residual.mode in MODEL_MODES:
                h_w, slope = self._residual.model_energy(obs)
                error = h_w - info["H"]
                parts.append([self._residual.model_correction, error, slope, error * slope])
            if self._base_state:
                parts += [np.ravel(v) for v in _public_state(base)]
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


class ZeroResidual:
    """The residual action a ≡ 0 as a policy (``reset(obs)``, ``act(obs)``), for a residual
    environment: the base controller alone, or in the adaptive modes the base with its
    adaptation law at the gain γ, the analytic design a learned gain is compared with."""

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
_WRAPPER_OPTIONS = ("base_kwargs", "target_scale", "base_randomization", "model_scale", "model_rate", "model_gain")
_WRAPPER_KEYS = ("base", "scale", "mode", "action_repeat", "base_state", *_WRAPPER_OPTIONS)
#: the residual ids' defaults, sized for learning: 10 s episodes from seeded random starts,
#: the agent acting every 10 control ticks (100 Hz): 1000 agent steps per episode
RESIDUAL_DEFAULTS = {"episode_seconds": 10.0, "initial_state": "random", "action_repeat": 10}


def make_residual_env(plant_id: str, **kwargs: Any) -> gym.Env:
    """``TaskFeatures(ResidualAction(gym.make(plant_id, **env_kwargs)))``.

    Keywords: ``base`` (controller name, default the plant's analytic controller; ``"none"``
    for learning from scratch), ``scale`` [N m] (default per plant and mode; without a base,
    the motor torque limit), ``mode``, ``action_repeat``, ``base_kwargs``, ``base_state``,
    ``target_scale``, ``base_randomization``, ``model_scale``, ``model_rate``, ``model_gain``
    (see :class:`ResidualAction`); every other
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
