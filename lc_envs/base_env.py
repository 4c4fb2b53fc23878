"""What every plant shares: a MuJoCo simulation, a Pinocchio model of its link side, a
limit-cycle task, and the Gymnasium step/reset/render loop.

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
- keywords are checked by :class:`~lc_envs.config.EnvConfig`: numbers given as strings or
  bools, time steps below ``MIN_TIMESTEP`` and episodes shorter than one control step raise
  ``ValueError``; a push scheduled after the episode's end warns once;
- rendering is paced in simulated time (:mod:`lc_envs.rendering`); each shipped MJCF has a
  fixed camera ``"side"`` (the default) and a tracking camera ``"track"``;
  ``camera_name=None`` gives the free camera. ``"human"`` is always offered; without a
  display it warns once and shows nothing;
- ``reset(options=...)`` takes a dict with an ``"initial_state"`` name or explicit plant state
  parts under the observation's slice names (e.g. ``{"q": ..., "qdot": ...}``); joint speeds
  above ``max_joint_velocity`` are rejected, since such a state would end the episode at once.

**The plant and its description.** A plant's keywords are of two kinds. Most describe the
robot and its task (the MJCF file or URDF, the joints, q_d, H_d, ...); the plant's
:attr:`~LimitCycleEnv.plant_options` (masses, inertias, a payload, friction, springs and
motors) change the simulated robot alone: what a controller designed from the description
would not know. :attr:`~LimitCycleEnv.nominal` is the plant as described, this environment's
keywords without its plant options (itself where none is set); every controller builds its
model from it (``baselines.policy``), so that ``gym.make(id, mass_scale=1.5)`` is a plant
heavier than its controllers believe, not a perfectly known heavier plant. Task defaults
that follow from the robot (Arm-v0's k_n and H_d) follow from the description too, so that
plant and controllers share one task.

Every step's ``info`` holds the task's terms at the true state (:meth:`LimitCycleTask.info
<lc_envs.tasks.LimitCycleTask.info>`: H, H_d, H̃, x, ẋ, v), the reward terms
(:mod:`lc_envs.reward`) and the tick's effort: ``motor_power`` uᵀω [W],
``torque_sq_integral`` ‖u‖² Δt [N² m² s], ``motor_work_pos`` max(0, uᵀω) Δt [J] and
``peak_torque`` max |u_i| [N m] of the applied torques u (wrappers that hold an action for
several ticks sum the integrals and take the maximum of the peaks).
"""

from __future__ import annotations

import math
import warnings
from abc import abstractmethod
from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

from lc_envs import HAS_DISPLAY
from lc_envs.actuation import ActuationDelay, checked_torques
from lc_envs.config import INITIAL_STATES, EnvConfig
from lc_envs.divergence import DivergenceCheck, diverged_info
from lc_envs.dynamics import RigidBodyModel
from lc_envs.observation import ObservationLayout, as_slice
from lc_envs.plant_edits import add_payload, as_com_offset, shift_com
from lc_envs.pushes import PushSchedule
from lc_envs.rendering import PACED_MODES, RENDER_FPS, FramePacer, camera_names, resolve_camera
from lc_envs.reward import LimitCycleReward
from lc_envs.tasks import LimitCycleTask
from lc_envs.validation import as_integer, as_vector, check_keys

__all__ = ["MAX_IMAGE_SIDE", "LimitCycleEnv"]

#: the largest rendered image side [pixels]: an offscreen frame is one OpenGL renderbuffer,
#: at most 16384 pixels a side on common drivers
MAX_IMAGE_SIDE = 16384


class LimitCycleEnv(MujocoEnv):
    """Base class; subclasses define the plant, the task and the observation layout."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array", "depth_array", "rgb_array_list"]}
    config_class: ClassVar[type[EnvConfig]]
    #: the free camera's pose (``camera_name=None``)
    default_camera_config: ClassVar[dict[str, Any]] = {}
    #: the keywords that change the simulated plant alone, never a controller's model (module docstring)
    plant_options: ClassVar[tuple[str, ...]] = ("payload", "com_offset")
    #: keywords of what is sensed, applied or done to the plant, not of what it is: the
    #: description (:attr:`nominal`) is built without them
    _not_described: ClassVar[tuple[str, ...]] = ("obs_noise", "action_delay", "pushes")

    def __init__(self, render_mode: str | None = None, width: int = 480, height: int = 480,
                 camera_name: str | None = "side", **kwargs: Any):
        self.config = self.config_class.from_kwargs(type(self).__name__, kwargs)
        defaults = self.config_class()
        #: the plant options this environment was given, where they differ from their defaults
        self.plant_kwargs = {k: v for k, v in kwargs.items()
                             if k in self.plant_options and not _same(v, getattr(defaults, k))}
        self._described_kwargs = {k: v for k, v in kwargs.items()
                                  if k not in self.plant_options and k not in self._not_described}
        self._nominal: LimitCycleEnv | None = None
        self._physics_dt = self.config.physics_dt  # None until the plant's default is read
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.width, self.height = (as_integer(v, f"{name} (pixels)", low=1, high=MAX_IMAGE_SIDE)
                                   for v, name in ((width, "width"), (height, "height")))
        source = self._plant_source()
        camera_name = resolve_camera(camera_name, self._camera_names())
        # frame_skip is fixed once the model (and its default timestep) is loaded
        MujocoEnv.__init__(
            self, source, 1, None, render_mode=render_mode, width=self.width, height=self.height,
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
        fps = RENDER_FPS if render_mode in PACED_MODES else int(round(1.0 / self._dt))
        self.metadata = {**type(self).metadata, "render_fps": fps}
        self._frames: list[np.ndarray] = []
        self._pacer = FramePacer(render_mode)
        self._warned_headless = False

        self.link_dofs = np.array([self.model.joint(j).dofadr[0] for j in self.link_joints])
        self.link_qpos = np.array([self.model.joint(j).qposadr[0] for j in self.link_joints])
        self._q_index, self._qdot_index = as_slice(self.link_qpos), as_slice(self.link_dofs)
        # the hard stops of the limited hinge and slide joints (±inf elsewhere) [rad, m]
        self._qpos_low, self._qpos_high = np.full(self.model.nq, -np.inf), np.full(self.model.nq, np.inf)
        for j in range(self.model.njnt):
            if self.model.jnt_limited[j] and int(self.model.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_HINGE),
                                                                              int(mujoco.mjtJoint.mjJNT_SLIDE)):
                adr = self.model.jnt_qposadr[j]
                self._qpos_low[adr], self._qpos_high[adr] = self.model.jnt_range[j]
        self.dynamics = self._rigid_body_model(self.model)
        self.task: LimitCycleTask = self._build_task()
        cfg = self.config
        self._check_energy_reach()
        self._check_centre_within_stops()
        self.reward = LimitCycleReward(cfg.energy_weight, cfg.constraint_weight, cfg.effort_weight,
                                       cfg.energy_reward_scale, cfg.constraint_reward_scale)
        self.pushes = PushSchedule(self.config.pushes, self.model, self.link_dofs)
        for push in self.pushes.pushes:
            if push.time >= self.config.episode_seconds:
                warnings.warn(f"pushes: the push at t = {push.time:g} s comes at or after episode_seconds = "
                              f"{self.config.episode_seconds:g} s and is never applied", stacklevel=2)

        self._layout = ObservationLayout(self.obs_slices, self._state_address, self.model.nq, self.model.nv)
        n_obs = self._layout.size
        self._motor_index = as_slice(self._motor_dofs())
        self._bind_views()
        # step ends the episode at t >= episode_seconds - dt / 2 (episode_steps steps)
        self._t_end = self.config.episode_seconds - 0.5 * self._dt
        self._divergence = DivergenceCheck(self.data, self.config.max_joint_velocity)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n_obs,), dtype=np.float64)
        limit = self.torque_limit
        self.action_space = spaces.Box(-limit.astype(np.float32), limit.astype(np.float32), dtype=np.float32)
        self._needs_reset = True
        self._last_obs = np.zeros(n_obs)
        self._delay = ActuationDelay(self.config.action_delay, self.model.nu)

    def _check_centre_within_stops(self) -> None:
        """ValueError if the orbit's centre q̄ lies beyond a link joint's hard stops (the MJCF's
        ranges, which MuJoCo reads in degrees unless ``<compiler angle="radian"/>``)."""
        low, high = self._qpos_low[self.link_qpos], self._qpos_high[self.link_qpos]
        outside = (self.task.q_bar < low) | (self.task.q_bar > high)
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            raise ValueError(f"q_d: the orbit's centre puts link joint {i} at {self.task.q_bar[i]:g} rad, beyond its "
                             f"range [{low[i]:g}, {high[i]:g}] rad in the MJCF (MuJoCo reads an MJCF's angles in "
                             f"degrees unless it says <compiler angle=\"radian\"/>)")

    def _check_energy_reach(self) -> None:
        """ValueError if an H_d of the schedule is more kinetic energy than the arm can hold below
        max_joint_velocity: the orbit passes through q̄, where all of H is kinetic, and its
        episodes would end as diverged at the first swing (a generous bound: every joint at the
        limit, ½ v² n tr M(q̄))."""
        h_d = max(value for _, value in self.task.schedule.as_list())
        v = self.config.max_joint_velocity
        reach = 0.5 * v * v * len(self.link_dofs) * float(np.trace(self.dynamics.mass_matrix(self.task.q_bar)))
        if h_d > reach:
            raise ValueError(f"H_d must be at most {reach:.4g} J here, got {h_d:g} J: more kinetic energy than the arm "
                             f"holds with every joint below max_joint_velocity = {v:g} rad/s")

    def _bind_views(self) -> None:
        # views into MuJoCo's state (its buffers live as long as the data): no copies per step
        self._qpos, self._qvel, self._ctrl = self.data.qpos, self.data.qvel, self.data.ctrl

    def __getstate__(self) -> dict[str, Any]:
        # a copy (pickle, deepcopy) gets MuJoCo data of its own: the views are rebound to it
        state = self.__dict__.copy()
        for name in ("_qpos", "_qvel", "_ctrl"):
            del state[name]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bind_views()

    # --- where the plant comes from (an MJCF file; a URDF robot overrides these) ------------

    def _plant_source(self) -> str:
        """The file the plant is built from (MujocoEnv's ``model_path``, ``self.fullpath``)."""
        #: the plant's MJCF file
        self.xml_path = self.config.xml_path
        return self.xml_path

    def _camera_names(self) -> tuple[str, ...]:
        """The plant's named cameras."""
        return camera_names(self.xml_path)

    def _compile_model(self) -> mujoco.MjModel:
        """The compiled MuJoCo model of the plant, before the keywords' overrides."""
        return mujoco.MjModel.from_xml_path(self.fullpath)

    def _rigid_body_model(self, model: mujoco.MjModel) -> RigidBodyModel:
        """The nominal model of the link side, with the compiled plant's inertias."""
        return RigidBodyModel.from_mjcf(self.xml_path, model)

    # --- to be defined by the plants ------------------------------------------------------

    @abstractmethod
    def _link_joints(self, model: mujoco.MjModel) -> tuple[str, ...]:
        """Names of the link joints in the MJCF file, in order (the Pinocchio model's)."""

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
        model = self._compile_model()
        if self._physics_dt is not None:
            model.opt.timestep = self._physics_dt
        #: names of the link joints in the MJCF file, in order
        self.link_joints = self._link_joints(model)
        self.config.validate_dims(len(self.link_joints))
        self._apply_plant_overrides(model)
        self._apply_plant_edits(model)
        limit = as_vector(self.config.torque_limit, model.nu, "torque_limit", low=0.0, low_inclusive=False)
        model.actuator_ctrlrange[:] = np.column_stack([-limit, limit])
        self.torque_limit = limit
        self._torque_low = -limit
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        data = mujoco.MjData(model)
        # the compiler's constants from the edited inertias: a body MuJoCo finds "simple" (one
        # hinge, aligned diagonal inertia: the elastic arms' rotors) takes its joint-space inertia
        # from dof_M0, which an edit of body_inertia alone leaves at the compiled value
        mujoco.mj_setConst(model, data)
        return model, data

    def _apply_plant_edits(self, model: mujoco.MjModel) -> None:
        """The centres of mass moved (``com_offset``), then the payload fixed to the last link."""
        cfg = self.config
        bodies = [model.jnt_bodyid[model.joint(j).id] for j in self.link_joints]
        cfg.com_offset = as_com_offset(cfg.com_offset, len(bodies))
        if cfg.com_offset is not None:
            for body, offset in zip(bodies, cfg.com_offset, strict=True):
                shift_com(model, body, offset)
        if cfg.payload is not None:
            add_payload(model, bodies[-1], cfg.payload)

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

    @property
    def plant(self) -> LimitCycleEnv:
        """The plant itself (a residual environment's ``plant`` is the plant it acts on)."""
        return self

    @property
    def nominal(self) -> LimitCycleEnv:
        """The plant as its description states it: an environment of this class with this one's
        keywords less its plant options (and less noise, delay and pushes), built when first
        asked for; this environment itself where no plant option is set. Controllers take
        their model, their view of the task and the springs and motors they know from it."""
        if not self.plant_kwargs:
            return self
        if self._nominal is None:
            self._nominal = type(self)(**self._described_kwargs)
        return self._nominal

    def plant_state(self) -> np.ndarray:
        """The plant's exact state in the observation's layout without H_d (no observation noise)."""
        return self._layout.state(self._qpos, self._qvel)

    def link_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇) of the link joints."""
        return self.data.qpos[self._q_index].copy(), self.data.qvel[self._qdot_index].copy()

    # --- Gymnasium API ----------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if options is not None and not isinstance(options, dict):
            raise TypeError(f"reset options must be a dict (or None), got {type(options).__name__}")
        options = dict(options or {})
        state_keys = [k for k in self.obs_slices if k != "H_d"]
        check_keys(options, ["initial_state", "pending_actions", *state_keys], f"reset option(s) for {self._name}")
        pending = options.pop("pending_actions", None)
        name = options.pop("initial_state", self.config.initial_state)
        if not isinstance(name, str) or name not in INITIAL_STATES:
            raise ValueError(f"options['initial_state'] must be 'paper', 'equilibrium' or 'random', got {name!r}")
        super(MujocoEnv, self).reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        qpos, qvel = self._initial_state(name)
        # a random start drawn beyond a hard stop starts at the stop (a large reset_noise_scale)
        qpos = np.clip(qpos, self._qpos_low, self._qpos_high)
        qpos, qvel = self._override_state(qpos, qvel, options)
        self.set_state(qpos, qvel)
        self.pushes.reset()
        self._needs_reset = False
        self._delay.reset(pending, self._check_action)
        h_d = self.task.schedule(self.data.time)
        obs = self._get_obs(h_d)
        self._last_obs = obs
        info = self._step_info(np.zeros(self.model.nu), h_d, float(self.data.time))
        self._frames = []
        self._pacer.reset()
        self._take_frame_if_due()
        return obs, info

    def pending_actions(self) -> list[np.ndarray]:
        """The actions received but not yet applied (oldest first; ``action_delay`` of them)."""
        return self._delay.pending()

    def _override_state(self, qpos: np.ndarray, qvel: np.ndarray, parts: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        vmax = self.config.max_joint_velocity
        for key, value in parts.items():
            adr, is_vel = self._state_address(key)
            target = qvel if is_vel else qpos
            # a speed the first step would call divergence is not a state to start from
            target[adr] = as_vector(value, len(adr), f"options[{key!r}]", low=-vmax if is_vel else None,
                                    high=vmax if is_vel else None)
            outside = (target[adr] < self._qpos_low[adr]) | (target[adr] > self._qpos_high[adr]) if not is_vel else []
            if np.any(outside):
                i = int(np.flatnonzero(outside)[0])
                raise ValueError(f"options[{key!r}]: entry {i} ({target[adr][i]:g}) is beyond its joint's hard stops "
                                 f"[{self._qpos_low[adr][i]:g}, {self._qpos_high[adr][i]:g}] (rad or m): not a "
                                 f"state the plant can be in")
        return qpos, qvel

    @abstractmethod
    def _state_address(self, key: str) -> tuple[np.ndarray, bool]:
        """(indices in qpos or qvel, is-velocity) of an observation slice name."""

    def step(self, action):
        if self._needs_reset:
            raise RuntimeError(f"{self._name}: call reset() before step() (the episode has ended or not begun)")
        u = self._delay(self._check_action(action))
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
            return self._last_obs.copy(), 0.0, False, True, self._diverged_info(reason, t_expected)
        t = d.time
        h_d = self.task.schedule(t)
        obs = self._get_obs(h_d)
        self._last_obs = obs
        info = self._step_info(u, h_d, t)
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
        if not self._pacer.due(self.data.time):
            return
        if self.render_mode == "rgb_array_list":
            self._frames.append(self.mujoco_renderer.render("rgb_array"))
        else:
            self.render()

    def _check_action(self, action) -> np.ndarray:
        return checked_torques(action, self._torque_low, self.torque_limit)

    @property
    def _name(self) -> str:
        return self.spec.id if self.spec is not None else type(self).__name__

    def _step_info(self, u: np.ndarray, h_d: float, t: float) -> dict[str, Any]:
        qvel, dt = self._qvel, self._dt
        info = self.task.info(self._qpos[self._q_index], qvel[self._qdot_index], h_d)
        power = float(u.dot(qvel[self._motor_index]))
        # filled in place: the step's info is built once per control tick
        info["time"] = t
        info["motor_power"] = power
        u_sq = float(u.dot(u))
        info["torque_sq_integral"] = u_sq * dt
        info["motor_work_pos"] = max(0.0, power) * dt
        info["peak_torque"] = float(np.abs(u).max())
        self.reward.add_terms(info, info["H_tilde"], info["x"], u_sq)
        info["diverged"] = False
        return info

    def end_episode(self, reason: str) -> dict[str, Any]:
        """End the episode from outside (a controller that failed at this state): the next
        ``step`` needs a ``reset``; the ``info`` of a diverged step with ``reason``."""
        self._needs_reset = True
        return self._diverged_info(reason, self.time)

    def _diverged_info(self, reason: str, t: float) -> dict[str, Any]:
        return diverged_info(reason, t, self.task.schedule(t), self.task.constraint.dim)

    def _get_obs(self, h_d: float) -> np.ndarray:
        noise = self.config.obs_noise
        return self._layout.observe(self._qpos, self._qvel, h_d, noise, self.np_random if noise > 0.0 else None)


def _same(value: Any, default: Any) -> bool:
    """True if a keyword's value is its default (a number or per-joint list equal to it, or both None)."""
    if value is None or default is None:
        return value is default
    try:
        return bool(np.all(np.asarray(value, dtype=float) == np.asarray(default, dtype=float)))
    except (TypeError, ValueError):
        return False
