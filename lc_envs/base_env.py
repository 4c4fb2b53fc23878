"""What ElasticArm-v0 and FrictionArm-v0 share: a MuJoCo plant, a Pinocchio model of its link
side, a limit-cycle task, and the Gymnasium step/reset/render loop.

Written after Gymnasium's MuJoCo v5 environments (``MujocoEnv`` subclass, keyword
configuration, ``info`` with the reward terms), with these differences:

- the episode length is a keyword (``episode_seconds``), so the environment truncates by
  itself (``info["truncation_reason"] == "time_limit"``) rather than through ``TimeLimit``;
- a numerically diverging simulation ends the episode with ``truncated=True`` and a reason
  (``info["truncation_reason"]``), and stepping again before ``reset`` raises; every step's
  ``info`` has the same keys, with ``info["diverged"]`` a bool and NaN for the values a
  diverged state does not have;
- actions are motor torques [N m]; they are validated (shape, NaN, inf raise ValueError),
  clipped to the documented limits and applied in float64;
- keywords are checked by :class:`EnvConfig`: numbers given as strings or bools, time steps
  below ``MIN_TIMESTEP`` and episodes shorter than one control step raise ``ValueError``; a
  push scheduled after the episode's end warns once;
- rendering is decoupled from control: ``"human"`` and ``"rgb_array_list"`` take frames at
  ``RENDER_FPS`` = 50 per simulated second whatever the control period, so that
  ``gym.make(id, render_mode="rgb_array_list")`` under ``RecordVideo`` writes a real-time
  video; ``"rgb_array"`` and ``"depth_array"`` render one frame per ``render()`` call
  (``render_fps`` is then the control rate). Each MJCF has a fixed camera ``"side"`` (the
  default) and a tracking camera ``"track"``; ``camera_name=None`` gives the free camera.
  ``"human"`` is always offered; without a display it warns once and shows nothing;
- ``reset(options=...)`` takes a dict with an ``"initial_state"`` name or explicit plant state
  parts under the observation's slice names (e.g. ``{"q": ..., "qdot": ...}``); joint speeds
  above ``max_joint_velocity`` are rejected, since such a state would end the episode at once.
"""

from __future__ import annotations

import collections
import dataclasses
import functools
import math
import warnings
from abc import abstractmethod
from importlib import resources
from typing import Any, ClassVar
from xml.etree import ElementTree

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

from lc_envs import HAS_DISPLAY
from lc_envs.dynamics import RigidBodyModel
from lc_envs.mujoco_compat import divergence_warning
from lc_envs.pushes import PushSchedule
from lc_envs.registration import check_episode_steps
from lc_envs.schedule import EnergySchedule
from lc_envs.tasks import LimitCycleTask
from lc_envs.validation import as_integer, as_scalar, as_vector, check_keys

__all__ = ["INITIAL_STATES", "MIN_TIMESTEP", "RENDER_FPS", "EnvConfig", "LimitCycleEnv"]

#: frames per simulated second of the "human" and "rgb_array_list" render modes
RENDER_FPS = 50
_PACED_MODES = ("human", "rgb_array_list")

# RecordVideo asks for a frame after every step; an "rgb_array_list" env answers with the
# frames due since the last call, usually none, which Gymnasium reports as a lost frame
warnings.filterwarnings("ignore", message=r".*Trying to capture render frame but 'env.render\(\)' has just been called")

INITIAL_STATES = ("paper", "equilibrium", "random")
#: the smallest control or physics time step accepted [s]
MIN_TIMESTEP = 1e-6


@dataclasses.dataclass
class EnvConfig:
    """Keyword arguments common to both environments (units in brackets).

    Attributes:
        H_d: desired energy [J]: a number, or a schedule ``[[time, H_d], ...]``.
        control_dt: control period [s], the time of one ``step``.
        physics_dt: MuJoCo timestep [s] (None: the MJCF file's); control_dt must be a
            whole multiple of it.
        episode_seconds: episode length [s].
        initial_state: ``"paper"`` (the paper's start, off the submanifold),
            ``"equilibrium"`` (at rest in the task's equilibrium) or ``"random"`` (seeded,
            near the submanifold; see the environment's docstring).
        reset_noise_scale: scale of the random start [rad, rad/s].
        pushes: schedule of impulses, see :mod:`lc_envs.pushes`.
        energy_weight: reward weight of H̃² [1/J²].
        constraint_weight: reward weight of ‖x‖² [1/(unit of x)²].
        effort_weight: reward weight of ‖u‖² [1/(N m)²].
        energy_reward_scale: σ_H [J] of a Cauchy loss for the energy term: the weight then
            multiplies σ_H² log(1 + H̃²/σ_H²) instead of H̃² (the same near zero, logarithmic
            beyond σ_H, so that the large errors of a transient do not swamp the reward of
            the precision near the cycle); None: quadratic.
        constraint_reward_scale: σ_x [units of x] of the same loss for ‖x‖²; None: quadratic.
        torque_limit: motor torque limit [N m], one number or one per motor.
        max_joint_velocity: any |q̇| or motor speed above it [rad/s] counts as divergence.
        obs_noise: standard deviation of Gaussian noise added to the plant-state part of each
            observation (its units: rad, rad/s); H_d and ``info`` stay exact. Seeded by reset.
        action_delay: the motors apply the action received this many control periods earlier
            (zero torque until the first one arrives); an integer >= 0.
    """

    H_d: float | list = 1.0
    control_dt: float = 1e-3
    physics_dt: float | None = None
    episode_seconds: float = 20.0
    initial_state: str = "paper"
    reset_noise_scale: float = 0.05
    pushes: list | None = None
    energy_weight: float = 1.0
    constraint_weight: float = 100.0
    effort_weight: float = 1e-5
    energy_reward_scale: float | None = None
    constraint_reward_scale: float | None = None
    torque_limit: float | list = 500.0
    max_joint_velocity: float = 200.0
    obs_noise: float = 0.0
    action_delay: int = 0

    @classmethod
    def from_kwargs(cls, env_id: str, kwargs: dict[str, Any]) -> EnvConfig:
        check_keys(kwargs, [f.name for f in dataclasses.fields(cls)], f"keyword argument(s) for {env_id}")
        config = cls(**kwargs)
        config.validate()
        return config

    def validate(self) -> None:
        """Check every field; raise ValueError naming the field and its accepted range."""
        self.schedule = EnergySchedule(self.H_d)
        # below a microsecond an episode is millions of steps per simulated second: a unit mistake
        self.control_dt = as_scalar(self.control_dt, "control_dt", low=MIN_TIMESTEP)
        if self.physics_dt is not None:
            self.physics_dt = as_scalar(self.physics_dt, "physics_dt", low=MIN_TIMESTEP)
        self.episode_seconds = as_scalar(self.episode_seconds, "episode_seconds", low=self.control_dt)
        if not isinstance(self.initial_state, str) or self.initial_state not in INITIAL_STATES:
            raise ValueError(f"initial_state must be 'paper', 'equilibrium' or 'random', got {self.initial_state!r}")
        self.reset_noise_scale = as_scalar(self.reset_noise_scale, "reset_noise_scale", low=0.0)
        for name in ("energy_weight", "constraint_weight", "effort_weight"):
            setattr(self, name, as_scalar(getattr(self, name), name, low=0.0))
        for name in ("energy_reward_scale", "constraint_reward_scale"):
            if getattr(self, name) is not None:
                setattr(self, name, as_scalar(getattr(self, name), name, low=0.0, low_inclusive=False))
        self.max_joint_velocity = as_scalar(self.max_joint_velocity, "max_joint_velocity", low=0.0, low_inclusive=False)
        self.obs_noise = as_scalar(self.obs_noise, "obs_noise", low=0.0)
        self.action_delay = as_integer(self.action_delay, "action_delay (control periods)", low=0)


class LimitCycleEnv(MujocoEnv):
    """Base class; subclasses define the plant, the task and the observation layout."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array", "depth_array", "rgb_array_list"]}
    env_id: ClassVar[str]
    xml_file: ClassVar[str]
    config_class: ClassVar[type[EnvConfig]]
    #: names of the link joints in the MJCF file, in order
    link_joints: ClassVar[tuple[str, ...]]
    #: the free camera's pose (``camera_name=None``)
    default_camera_config: ClassVar[dict[str, Any]] = {}

    def __init__(self, render_mode: str | None = None, width: int = 480, height: int = 480,
                 camera_name: str | None = "side", **kwargs: Any):
        self.config = self.config_class.from_kwargs(self.env_id, kwargs)
        self.xml_path = str(resources.files("lc_envs") / "assets" / self.xml_file)
        self._physics_dt = self.config.physics_dt  # None until the MJCF default is read
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.width, self.height = as_integer(width, "width", low=1), as_integer(height, "height", low=1)
        cameras = _camera_names(self.xml_path)
        if camera_name is not None and camera_name not in cameras:
            raise ValueError(f"camera_name must be one of {cameras} or None (the free camera), got {camera_name!r}")
        # frame_skip is fixed once the model (and its default timestep) is loaded
        MujocoEnv.__init__(
            self, self.xml_path, 1, None, render_mode=render_mode, width=self.width, height=self.height,
            camera_name=camera_name, default_camera_config=self.default_camera_config,
        )
        ratio = self.config.control_dt / self.model.opt.timestep
        self.frame_skip = int(round(ratio))
        if self.frame_skip < 1 or abs(ratio - self.frame_skip) > 1e-9 * ratio:
            raise ValueError(
                f"control_dt ({self.config.control_dt} s) must be a whole multiple of physics_dt "
                f"({self.model.opt.timestep} s)"
            )
        self._dt = self.model.opt.timestep * self.frame_skip
        # the step at which the episode ends (see step: t >= episode_seconds - dt / 2)
        self.episode_steps = max(1, math.ceil(self.config.episode_seconds / self._dt - 0.5))
        check_episode_steps(self.env_id, self.episode_steps)
        fps = RENDER_FPS if render_mode in _PACED_MODES else int(round(1.0 / self._dt))
        self.metadata = {**type(self).metadata, "render_fps": fps}
        self._frames: list[np.ndarray] = []
        self._next_frame_time = 0.0
        self._warned_headless = False

        self.link_dofs = np.array([self.model.joint(j).dofadr[0] for j in self.link_joints])
        self.link_qpos = np.array([self.model.joint(j).qposadr[0] for j in self.link_joints])
        self._q_index, self._qdot_index = _as_slice(self.link_qpos), _as_slice(self.link_dofs)
        self.dynamics = RigidBodyModel(self.xml_path, self.model)
        self.task: LimitCycleTask = self._build_task()
        self.pushes = PushSchedule(self.config.pushes, self.model, self.link_dofs)
        for push in self.pushes.pushes:
            if push.time >= self.config.episode_seconds:
                warnings.warn(f"pushes: the push at t = {push.time:g} s comes at or after episode_seconds = "
                              f"{self.config.episode_seconds:g} s and is never applied", stacklevel=2)

        self._obs_index = self._observation_index()
        n_obs = len(self._obs_index)
        self._obs_identity = bool(np.array_equal(self._obs_index, np.arange(n_obs)))
        h_d = self.obs_slices["H_d"]
        self._state_index = np.delete(self._obs_index, np.arange(n_obs)[h_d])
        self._motor_index = _as_slice(self._motor_dofs())
        # views into MuJoCo's state (its buffers live as long as the data): no copies per step
        self._qpos, self._qvel, self._ctrl = self.data.qpos, self.data.qvel, self.data.ctrl
        self._paced = render_mode in _PACED_MODES
        # step ends the episode at t >= episode_seconds - dt / 2 (episode_steps steps)
        self._t_end = self.config.episode_seconds - 0.5 * self._dt
        self._action_shape = (self.model.nu,)
        self._vmax2 = self.config.max_joint_velocity ** 2
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n_obs,), dtype=np.float64)
        limit = self.torque_limit
        self.action_space = spaces.Box(-limit.astype(np.float32), limit.astype(np.float32), dtype=np.float32)
        self._needs_reset = True
        self._last_obs = np.zeros(n_obs)
        self._noise_mask = np.array([i not in range(*self.obs_slices["H_d"].indices(n_obs)) for i in range(n_obs)])
        self._pending: collections.deque[np.ndarray] = collections.deque()

    # --- to be defined by the plants ------------------------------------------------------

    @property
    @abstractmethod
    def obs_slices(self) -> dict[str, slice]:
        """Named slices of the observation vector."""

    @abstractmethod
    def _apply_plant_overrides(self, model: mujoco.MjModel) -> None:
        """Write the plant parameter keywords into the compiled MuJoCo model."""

    @abstractmethod
    def _build_task(self) -> LimitCycleTask:
        """The task of this plant, from the configuration."""

    @abstractmethod
    def _initial_state(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(qpos, qvel) of the MuJoCo model for an ``initial_state`` name."""

    @abstractmethod
    def physical_energy(self) -> float:
        """Total mechanical energy of the plant [J] (kinetic + gravity + springs)."""

    @abstractmethod
    def _motor_dofs(self) -> np.ndarray:
        """Indices in qvel of the joints the motors drive."""

    def motor_velocity(self) -> np.ndarray:
        """Angular velocity of the motors [rad/s], for the motor power uᵀω."""
        return self.data.qvel[self._motor_index].copy()

    # --- MuJoCo set-up ----------------------------------------------------------------------

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model = mujoco.MjModel.from_xml_path(self.fullpath)
        if self._physics_dt is not None:
            model.opt.timestep = self._physics_dt
        self._apply_plant_overrides(model)
        limit = as_vector(self.config.torque_limit, model.nu, "torque_limit", low=0.0, low_inclusive=False)
        model.actuator_ctrlrange[:] = np.column_stack([-limit, limit])
        self.torque_limit = limit
        self._torque_low = -limit
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    # --- properties used by controllers -----------------------------------------------------

    @property
    def dt(self) -> float:
        """Control period [s]: the simulated time of one ``step``."""
        return self._dt

    @property
    def control_dt(self) -> float:
        """Control period [s] (= ``dt``)."""
        return self._dt

    @property
    def time(self) -> float:
        """Simulated time since reset [s]."""
        return float(self.data.time)

    def plant_state(self) -> np.ndarray:
        """The plant's exact state in the observation's layout without H_d (no observation noise)."""
        return np.concatenate((self._qpos, self._qvel)).take(self._state_index)

    def link_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇) of the link joints."""
        return self.data.qpos[self._q_index].copy(), self.data.qvel[self._qdot_index].copy()

    # --- Gymnasium API ----------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if options is not None and not isinstance(options, dict):
            raise TypeError(f"reset options must be a dict (or None), got {type(options).__name__}")
        options = dict(options or {})
        state_keys = [k for k in self.obs_slices if k != "H_d"]
        check_keys(options, ["initial_state", "pending_actions", *state_keys], f"reset option(s) for {self.env_id}")
        pending = options.pop("pending_actions", None)
        name = options.pop("initial_state", self.config.initial_state)
        if not isinstance(name, str) or name not in INITIAL_STATES:
            raise ValueError(f"options['initial_state'] must be 'paper', 'equilibrium' or 'random', got {name!r}")
        super(MujocoEnv, self).reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        qpos, qvel = self._initial_state(name)
        qpos, qvel = self._override_state(qpos, qvel, options)
        self.set_state(qpos, qvel)
        self.pushes.reset()
        self._needs_reset = False
        self._pending = collections.deque(np.zeros(self.model.nu) for _ in range(self.config.action_delay))
        if pending is not None:
            self._set_pending(pending)
        h_d = self.task.schedule(self.data.time)
        obs = self._get_obs(h_d)
        self._last_obs = obs
        info = self._task_info(np.zeros(self.model.nu), h_d, float(self.data.time))
        self._frames = []
        self._next_frame_time = 0.0
        self._take_frame_if_due()
        return obs, info

    def pending_actions(self) -> list[np.ndarray]:
        """The actions received but not yet applied (oldest first; ``action_delay`` of them)."""
        return [a.copy() for a in self._pending]

    def _set_pending(self, pending) -> None:
        actions = [self._check_action(a) for a in pending]
        if len(actions) != self.config.action_delay:
            raise ValueError(f"options['pending_actions'] must hold action_delay = {self.config.action_delay} actions, "
                             f"got {len(actions)}")
        self._pending = collections.deque(actions)

    def _override_state(self, qpos: np.ndarray, qvel: np.ndarray, parts: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        vmax = self.config.max_joint_velocity
        for key, value in parts.items():
            adr, is_vel = self._state_address(key)
            target = qvel if is_vel else qpos
            # a speed the first step would call divergence is not a state to start from
            target[adr] = as_vector(value, len(adr), f"options[{key!r}]", low=-vmax if is_vel else None,
                                    high=vmax if is_vel else None)
        return qpos, qvel

    @abstractmethod
    def _state_address(self, key: str) -> tuple[np.ndarray, bool]:
        """(indices in qpos or qvel, is-velocity) of an observation slice name."""

    def step(self, action):
        if self._needs_reset:
            raise RuntimeError(f"{self.env_id}: call reset() before step() (the episode has ended or not begun)")
        u = self._check_action(action)
        if self._pending:  # actuation delay: apply the oldest pending action
            self._pending.append(u)
            u = self._pending.popleft()
        m, d = self.model, self.data
        self._ctrl[:] = u
        t_expected = d.time + self._dt
        if self.pushes.pushes and self.pushes.due_before(t_expected):
            for _ in range(self.frame_skip):
                self.pushes.apply_due(m, d)
                mujoco.mj_step(m, d)
        else:
            mujoco.mj_step(m, d, nstep=self.frame_skip)

        reason = self._divergence(t_expected)
        if reason is not None:
            self._needs_reset = True
            return self._last_obs.copy(), 0.0, False, True, self._diverged_info(reason)
        t = d.time
        h_d = self.task.schedule(t)
        obs = self._get_obs(h_d)
        self._last_obs = obs
        info = self._task_info(u, h_d, t)
        reward = info["reward_energy"] + info["reward_constraint"] + info["reward_effort"]
        truncated = t >= self._t_end
        if truncated:
            self._needs_reset = True
            info["truncation_reason"] = "time_limit"
        self._take_frame_if_due()
        return obs, reward, False, truncated, info

    def render(self):
        """The current frame (``"rgb_array"``, ``"depth_array"``), the frames taken since the
        last call (``"rgb_array_list"``), or a viewer update (``"human"``)."""
        if self.render_mode == "rgb_array_list":
            frames, self._frames = self._frames, []
            return frames
        if self.render_mode == "human" and not HAS_DISPLAY:
            if not self._warned_headless:
                warnings.warn("render_mode='human' needs a display; none was found, so nothing is shown", stacklevel=2)
                self._warned_headless = True
            return None
        return self.mujoco_renderer.render(self.render_mode)

    def _take_frame_if_due(self) -> None:
        # paced modes: one frame per 1/RENDER_FPS of simulated time, whatever the control period
        if not self._paced or self.data.time < self._next_frame_time - 1e-9:
            return
        self._next_frame_time += 1.0 / RENDER_FPS
        if self.render_mode == "rgb_array_list":
            self._frames.append(self.mujoco_renderer.render("rgb_array"))
        else:
            self.render()

    def _check_action(self, action) -> np.ndarray:
        try:
            u = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action must be an array of {self.model.nu} motor torques [N m], got {action!r}") from None
        if u.shape != self._action_shape:
            raise ValueError(f"action must have shape ({self.model.nu},), got shape {u.shape}")
        # one dot product is finite for every finite action but the huge (> 1e154 N m) ones
        if not math.isfinite(u.dot(u)) and not np.isfinite(u).all():
            raise ValueError(f"action contains NaN or inf: {u.tolist()}")
        return u.clip(self._torque_low, self.torque_limit)

    def _task_info(self, u: np.ndarray, h_d: float, t: float) -> dict[str, Any]:
        cfg, qvel = self.config, self._qvel
        h, x, xdot, v = self.task.terms(self._qpos[self._q_index], qvel[self._qdot_index])
        h_tilde = h - h_d
        return {
            "time": t,
            "H": h,
            "H_d": h_d,
            "H_tilde": h_tilde,
            "x": x,
            "xdot": xdot,
            "v": v,
            "motor_power": float(u.dot(qvel[self._motor_index])),
            "reward_energy": -cfg.energy_weight * _loss(h_tilde * h_tilde, cfg.energy_reward_scale),
            "reward_constraint": -cfg.constraint_weight * _loss(float(x.dot(x)), cfg.constraint_reward_scale),
            "reward_effort": -cfg.effort_weight * float(u.dot(u)),
            "diverged": False,
        }

    def _diverged_info(self, reason: str) -> dict[str, Any]:
        """The keys of every step's ``info``, NaN where the diverged state gives no value."""
        nan, m = float("nan"), self.task.constraint.dim
        return {"time": self.time, "H": nan, "H_d": self.task.schedule(self.time), "H_tilde": nan,
                "x": np.full(m, nan), "xdot": np.full(m, nan), "v": nan, "motor_power": nan, "reward_energy": nan,
                "reward_constraint": nan, "reward_effort": nan, "diverged": True, "truncation_reason": reason}

    def _divergence(self, t_expected: float) -> str | None:
        d = self.data
        # MuJoCo meets a NaN or a huge acceleration by resetting the state (time included)
        # and counting a warning; a clock that fell back is the cheap sign of that
        if d.time < t_expected - 1e-9:
            return f"diverged: MuJoCo {divergence_warning(d) or 'reset'} before t={t_expected:.4f} s"
        qvel, qpos = self._qvel, self._qpos
        # ‖q̇‖₂ bounds every |q̇_i|: one dot product decides the common case (NaN fails it too)
        if qvel.dot(qvel) <= self._vmax2 and math.isfinite(qpos.dot(qpos)):
            return None
        if not (np.isfinite(qvel).all() and np.isfinite(qpos).all()):
            return f"diverged: non-finite state at t={self.time:.4f} s"
        speed = float(np.abs(qvel).max())
        if speed > self.config.max_joint_velocity:
            return f"diverged: joint speed {speed:.1f} rad/s > max_joint_velocity at t={self.time:.4f} s"
        return None

    def _get_obs(self, h_d: float) -> np.ndarray:
        obs = np.concatenate((self._qpos, self._qvel, (h_d,)))
        if not self._obs_identity:
            obs = obs.take(self._obs_index)
        if self.config.obs_noise > 0.0:
            obs[self._noise_mask] += self.config.obs_noise * self.np_random.standard_normal(int(self._noise_mask.sum()))
        return obs

    def _observation_index(self) -> np.ndarray:
        """Indices into [qpos; qvel; H_d] that give the observation, in ``obs_slices`` order."""
        nq, nv = self.model.nq, self.model.nv
        index = np.zeros(max(s.stop for s in self.obs_slices.values()), dtype=int)
        for key, sl in self.obs_slices.items():
            if key == "H_d":
                index[sl] = nq + nv
            else:
                adr, is_vel = self._state_address(key)
                index[sl] = adr + (nq if is_vel else 0)
        return index


def _loss(square: float, scale: float | None) -> float:
    """The squared error itself, or its Cauchy loss σ² log(1 + e²/σ²) with σ = ``scale``."""
    if scale is None:
        return square
    return scale * scale * math.log1p(square / (scale * scale))


def _as_slice(index: np.ndarray) -> slice | np.ndarray:
    """A contiguous ascending index as a slice (views, no copies), any other as it is."""
    if len(index) and np.array_equal(index, np.arange(index[0], index[0] + len(index))):
        return slice(int(index[0]), int(index[0]) + len(index))
    return index


@functools.cache
def _camera_names(xml_path: str) -> tuple[str, ...]:
    """The named cameras of an MJCF file."""
    return tuple(c.get("name") for c in ElementTree.parse(xml_path).iter("camera") if c.get("name"))
