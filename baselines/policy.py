"""Analytic controllers as policies: sampled-data dynamic state feedback.

Every controller has an internal state ξ (possibly empty) and is described by
ξ̇ = f(ξ, plant state), u = h(ξ, plant state). Sampled with the environment's control period
Δt: at each tick ``act(obs)`` returns u_k = h(ξ_k, obs_k), which the environment holds
(zero-order hold), and then advances ξ_{k+1} = ξ_k + Δt f(ξ_k, obs_k) (explicit Euler unless a
controller says otherwise). As Δt → 0 the closed loop tends to the continuous one.

The interface is the one Stable-Baselines3 uses for its policies, so ``evaluate_policy``
and lc-eval treat analytic and learned policies alike:

- ``reset(obs)`` starts an episode (initializes ξ from the first observation);
- ``act(obs)`` is one control tick for a single observation (``reset`` must come first);
  ``act(obs, link_torque=r)`` adds r to the link torque the law asks for (the desired link
  torque τ_d of an elastic-joint design, which its torque loop then realizes; the motor
  torque of a rigid one): the entry point of a residual that acts through the design;
- ``predict(obs, state=None, episode_start=None, deterministic=True)`` accepts a batch of
  observations from a vectorized environment, keeps one internal state per sub-environment
  and resets it where ``episode_start`` is true.

The base class owns what every controller shares: the gains (:mod:`baselines.gains`), the
controller's model and its view of the task (:meth:`lc_envs.tasks.LimitCycleTask.for_model`),
checking and reading the observation, the diagnostics of the last tick and the internal
state. A bad observation (wrong shape, NaN or inf, H_d < 0) raises ``ValueError`` before any
internal state changes; a tick that fails later (torques or an energy balance that come out
non-finite, a solver that finds no solution) raises and leaves the controller exactly as it
was before the call: a tick replaces the arrays of the internal state, never writes into
them, so keeping their references undoes it (:meth:`_save`).

With ``adaptation=True`` (names ``"<controller>+adaptation"``) a controller also corrects its
own model online from the measured energy balance (:mod:`baselines.adaptation`): once a
tick's torques are computed it adds the tick to the estimator, and where a window closes it
sets the links of its model (a private copy) in place and refreshes what depends on them
(:meth:`_model_changed`), from the next tick on: the command goes out with the model it
started with, and the window's linear algebra follows it. The estimator's state is part of
``state_dict``.
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from baselines.adaptation import EnergyBalanceEstimator
from baselines.drive_identification import DriveBalanceEstimator
from baselines.gains import Gains, default_gains
from baselines.protocol import check_unwrapped_spaces
from lc_envs.base_env import LimitCycleEnv
from lc_envs.registration import plant_of

__all__ = ["AnalyticController", "described_plant"]


def described_plant(plant: LimitCycleEnv, model: str) -> LimitCycleEnv:
    """The plant a controller's model comes from: ``plant.nominal`` (its description, without
    the plant options) for ``model="nominal"``, the plant as simulated for ``model="plant"``."""
    return plant if model == "plant" else plant.nominal


class AnalyticController(ABC):
    """Base class of the analytic limit-cycle controllers.

    Args:
        env: the environment (wrapped or not); the controller reads its control period and
            observation layout, and from the plant's description (``gains.model``,
            :func:`described_plant`) its task and its Pinocchio model (perturbed through
            ``model_mass_scale``): a plant option never reaches the controller's model.
        gains: the controller's gains (default: the plant declaration's, :func:`~baselines.gains.default_gains`).
        **overrides: single gains or options replacing those of ``gains``.
    """

    #: registry name
    name: ClassVar[str] = ""
    #: the gains class of this controller
    gains_class: ClassVar[type[Gains]]
    #: attributes that make up the internal state ξ (see ``state_dict``)
    state_attributes: ClassVar[tuple[str, ...]] = ()
    #: the observation parts the control law reads, in the order ``_act`` receives them
    plant_parts: ClassVar[tuple[str, ...]] = ("q", "qdot")

    def __init__(self, env, gains: Gains | None = None, **overrides: Any):
        plant = getattr(env, "unwrapped", None)
        if not isinstance(plant, LimitCycleEnv):
            raise TypeError(f"{self.name} needs an lc_envs plant environment (gym.make('lc_envs/...')), got {env!r}")
        check_unwrapped_spaces(env, self.name)
        declaration = plant_of(plant)
        if gains is None:
            source = described_plant(plant, overrides.get("model", "nominal"))
            gains = default_gains(self.gains_class, declaration, source, overrides.get("model_mass_scale", 1.0))
        if not isinstance(gains, self.gains_class):
            raise TypeError(f"{self.name} takes {self.gains_class.__name__}, got {type(gains).__name__}")
        self.gains = gains.replace(**overrides).shaped(plant.dynamics.nq)
        #: the plant the controller's model comes from (``gains.model``): its description, or the
        #: plant itself; never held, so that a copy of the controller does not copy it
        source = described_plant(plant, self.gains.model)
        #: the id of the plant the controller was built for
        self.env_id = declaration.id
        self.dt = plant.control_dt
        self.obs_slices = plant.obs_slices
        #: the observation and action spaces of the environment the controller was built for
        self.observation_space = plant.observation_space
        self.action_space = plant.action_space
        self._obs_shape = plant.observation_space.shape
        self.action_low = plant.action_space.low.astype(np.float64)
        self.action_high = plant.action_space.high.astype(np.float64)
        self._parts = tuple(self.obs_slices[name] for name in self.plant_parts)
        self._h_d_index = self.obs_slices["H_d"].start
        self._ready = False
        adaptive = self.gains.adaptation
        given = [k for k in overrides if k.startswith("adaptation_")]
        if given and not adaptive:
            raise ValueError(f"{self.name}: {', '.join(given)} set(s) the model adaptation, which is off: use the design "
                             f"'{self.name}+adaptation' (or adaptation=True)")
        given = [k for k in overrides if k.startswith("drive_")]
        if given and not getattr(self.gains, "drive_identified", False):
            raise ValueError(f"{self.name}: {', '.join(given)} set(s) the drive identification, which is off: "
                             "pass identify_drive=True")
        self._given = frozenset(overrides)
        # an adapting controller rescales its model in place: it needs a copy of its own
        own = adaptive or not self.gains.nominal_model
        self.model = source.dynamics.perturbed(self.gains.model_mass_scale) if own else source.dynamics
        self._described_task = source.task
        #: the task as the controller's model sees it (its energy, nullspace terms, q̄)
        self.task = source.task.for_model(self.model)
        self._last: dict[str, Any] = {}
        self._batch: list[AnalyticController] = []
        #: the model's online correction (None unless ``adaptation``)
        self.adaptation: EnergyBalanceEstimator | None = None
        #: the drive's identification on an elastic-joint arm (None unless ``identify_drive``;
        #: the elastic controllers start it, :meth:`_identify_drive`)
        self.drive: DriveBalanceEstimator | None = None
        if adaptive:
            # even numbers of control periods (Simpson's rule): a default is rounded to the nearest,
            # a value given must be one, and a window must outlast its boundary block
            blend, window = (self._even_ticks(name, name in overrides) for name in ("adaptation_blend", "adaptation_window"))
            if window <= blend:
                raise ValueError(f"{self.name}: adaptation_window ({window * self.dt:g} s) must be longer than "
                                 f"adaptation_blend ({blend * self.dt:g} s)")
            g = self.gains
            self.adaptation = EnergyBalanceEstimator(self.model, self.dt, window, blend, g.adaptation_prior,
                                                     g.adaptation_noise, g.adaptation_threshold,
                                                     friction="theta" not in self.plant_parts,
                                                     payload_std=g.adaptation_payload,
                                                     payload_reach=g.adaptation_payload_reach)

    def _even_ticks(self, name: str, given: bool) -> int:
        """The gain ``name`` [s] as an even number (≥ 2) of control periods."""
        seconds = getattr(self.gains, name)
        ticks = max(2, 2 * round(0.5 * seconds / self.dt))
        if given and abs(ticks * self.dt - seconds) > 1e-9 * max(seconds, self.dt):
            raise ValueError(f"{self.name}: {name} must be an even number (>= 2) of control periods of {self.dt:g} s, "
                             f"got {seconds:g} s; the nearest is {ticks * self.dt:g} s")
        return ticks

    # --- one episode, one observation -----------------------------------------------------

    def reset(self, obs: np.ndarray) -> None:
        """Initialize the internal state from the first observation of an episode."""
        obs = self._checked(obs)
        parts = tuple(obs[s] for s in self._parts)
        if self.adaptation is not None:
            self.adaptation.reset()
            self._set_link_parameters(self.adaptation.link_parameters())
        if self.drive is not None:
            self.drive.reset()
            self._set_drive(*self.drive.prior.T)
        self._reset(*parts)
        self._last = {}
        self._ready = True

    def act(self, obs: np.ndarray, link_torque: np.ndarray | None = None) -> np.ndarray:
        """Motor torques [N m] for this tick; advances the internal state by one period.

        Args:
            obs: the environment's observation.
            link_torque: a torque [N m] (one per link joint) added to the link torque the
                law asks for (module docstring); None adds nothing.
        """
        if not self._ready:
            raise RuntimeError(f"{self.name}: call reset(obs) at the start of an episode before act(obs)")
        obs = self._checked(obs)
        if link_torque is not None:
            link_torque = np.asarray(link_torque, dtype=np.float64)
            if link_torque.shape != self.action_low.shape or not np.isfinite(link_torque).all():
                raise ValueError(f"{self.name}: link_torque must be {self.action_low.shape[0]} finite torques [N m], "
                                 f"got {link_torque.tolist()}")
        parts = tuple(obs[s] for s in self._parts)
        saved = self._save()
        phi = drive = None
        try:
            u = self._act(*parts, float(obs[self._h_d_index]), link_torque)
            if not math.isfinite(u.dot(u)) and not np.isfinite(u).all():
                raise ValueError(f"{self.name}: the control law gave non-finite torques {u.tolist()} for this state")
            for name in self.state_attributes:
                value = getattr(self, name)
                if not math.isfinite(value.dot(value)) and not np.isfinite(value).all():
                    raise ValueError(f"{self.name}: the internal state {name} would become non-finite at this state")
            if self.adaptation is not None:  # after the torques: a failed tick leaves it untouched
                phi = self.adaptation.tick(parts[0], parts[1], self._drive_torque(parts, self.adaptation.tau))
            if self.drive is not None:  # E(3b)'s momentum balance: θ̇ and the deflection θ − q
                drive = self.drive.tick(parts[3], parts[2] - parts[0])
        except Exception:
            self._restore(saved)
            raise
        if phi is not None:
            self._set_link_parameters(phi)
        if drive is not None:
            self._set_drive(*drive)
        if self.adaptation is not None or self.drive is not None:
            self._parts_now = parts
            self.command_sent(u)
        return u

    def _save(self) -> tuple:
        """References to what a tick replaces: the internal state (whose arrays a tick replaces,
        never writes into) and the diagnostics; :meth:`_restore` undoes a failed tick with them."""
        return tuple(getattr(self, name) for name in self.state_attributes) + (self._last,)

    def _restore(self, saved: tuple) -> None:
        for name, value in zip((*self.state_attributes, "_last"), saved, strict=True):
            setattr(self, name, value)

    def command_sent(self, u: np.ndarray) -> None:
        """Tell the controller the motor torques [N m] sent at this tick, when they differ from
        what :meth:`act` returned (a residual added to them): an adapting controller balances
        the energy with them (clipped to the limits, as the plant applies them)."""
        applied = np.clip(u, self.action_low, self.action_high)
        if self.adaptation is not None:
            self.adaptation.start_torque(self._drive_torque(self._parts_now, applied))
        if self.drive is not None:
            self.drive.start_torque(applied)

    def _drive_torque(self, parts: tuple[np.ndarray, ...], command: np.ndarray) -> np.ndarray:
        """The torque the drive applies to the links [N m] at the measured state, under a held
        motor command: the command itself on a rigid-joint arm, the spring torque K(θ − q) on an
        elastic-joint one (whatever the command)."""
        return command

    def _set_link_parameters(self, phi: np.ndarray) -> None:
        """Set the links of the controller's model in place to the dynamic parameters ``phi``
        (n × 10, Pinocchio's order) and refresh what depends on the model."""
        model = self.model.model
        for jid, row in enumerate(phi, start=1):
            model.inertias[jid] = pin.Inertia.FromDynamicParameters(row)
        self._model_changed()

    def _identify_drive(self, stiffness: np.ndarray, motor_inertia: np.ndarray) -> None:
        """Start the drive's identification (``identify_drive``, by default with the adaptation)
        from the description's K and B."""
        g = self.gains
        if not g.drive_identified:
            return
        blend, window = (self._even_ticks(name, name in self._given) for name in ("drive_blend", "drive_window"))
        if window <= 2 * blend:
            raise ValueError(f"{self.name}: drive_window ({window * self.dt:g} s) must be longer than twice drive_blend "
                             f"({blend * self.dt:g} s)")
        self.drive = DriveBalanceEstimator(stiffness, motor_inertia, self.dt, window, blend, g.drive_prior,
                                           g.drive_noise, g.drive_threshold)

    def _set_drive(self, motor_inertia: np.ndarray, stiffness: np.ndarray) -> None:
        """Use these B [kg m²] and K [N m/rad] in the control law (the elastic controllers)."""
        raise NotImplementedError(f"{self.name} has no elastic drive")

    def _model_changed(self) -> None:
        """Refresh the model-dependent parts after the model's parameters changed (the task's q̄
        and U(q̄); subclasses add their own)."""
        self.task = self._described_task.for_model(self.model)

    @abstractmethod
    def _reset(self, *parts: np.ndarray) -> None:
        """Initialize the internal state from the first observation's ``plant_parts``."""

    @abstractmethod
    def _act(self, *parts_h_d_and_link_torque) -> np.ndarray:
        """The torques for the ``plant_parts`` of an observation, H_d [J] and the added link
        torque (or None); commits the internal state of the next tick only once everything
        is computed."""

    def _described(self, env) -> LimitCycleEnv:
        """The plant of ``env`` that the controller's model comes from (:func:`described_plant`)."""
        return described_plant(env.unwrapped, self.gains.model)

    def _checked(self, obs) -> np.ndarray:
        """The observation as float64, or ValueError naming what is wrong with it."""
        try:
            obs = np.asarray(obs, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{self.name}: observation must be an array of numbers, got {obs!r}") from None
        if obs.shape != self._obs_shape:
            raise ValueError(f"{self.name}: observation must have shape {self.observation_space.shape} "
                             f"({self.env_id}), got {obs.shape}")
        if not math.isfinite(obs.dot(obs)) and not np.isfinite(obs).all():
            raise ValueError(f"{self.name}: observation contains NaN or inf: {obs.tolist()}")
        if obs[self._h_d_index] < 0.0:
            raise ValueError(f"{self.name}: observation's H_d must be >= 0 J, got {obs[self._h_d_index]}")
        return obs

    def energy_estimate(self, obs: np.ndarray) -> float:
        """The energy H [J] the controller's model assigns to the state in ``obs``, with its
        current internal state: the energy it regulates towards H_d (the plant's own differs
        under a model error)."""
        obs = self._checked(obs)
        q, qdot = obs[self.obs_slices["q"]], obs[self.obs_slices["qdot"]]
        return self.task.terms(q, qdot)[0]

    def diagnostics(self) -> dict[str, Any]:
        """Controller-internal quantities of the last tick, for logging and plots."""
        return dict(self._last)

    def state_dict(self) -> dict[str, np.ndarray]:
        """A copy of the internal state ξ (to restore it later, e.g. for return maps); with
        ``adaptation``, the estimator's state too (keys ``_adaptation.*``)."""
        state = {name: np.array(getattr(self, name), dtype=float, copy=True) for name in self.state_attributes}
        if self.adaptation is not None:
            state.update({f"_adaptation.{k}": v for k, v in self.adaptation.state_dict().items()})
        if self.drive is not None:
            state.update({f"_drive.{k}": v for k, v in self.drive.state_dict().items()})
        return state

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore an internal state from ``state_dict`` (and the model it was computed with).

        Raises:
            ValueError: naming the keys the state lacks.
        """
        needed = [*self.state_attributes, *(f"_adaptation.{k}" for k in
                                            (self.adaptation.state_keys if self.adaptation is not None else ())),
                  *(f"_drive.{k}" for k in (self.drive.state_keys if self.drive is not None else ()))]
        missing = [k for k in needed if k not in state]
        if missing:
            raise ValueError(f"{self.name}: the state lacks {', '.join(missing)} (a state_dict of another controller?)")
        for name in self.state_attributes:
            setattr(self, name, np.array(state[name], dtype=float, copy=True))
        if self.adaptation is not None:
            self.adaptation.load_state_dict({k: state[f"_adaptation.{k}"] for k in self.adaptation.state_keys})
            self._set_link_parameters(self.adaptation.link_parameters())
        if self.drive is not None:
            self.drive.load_state_dict({k: state[f"_drive.{k}"] for k in self.drive.state_keys})
            self._set_drive(*self.drive.in_use.T)

    def check_env(self, env) -> None:
        """Raise ValueError if ``env`` is not an environment of the kind the controller was built for.

        A bare observation vector does not say which environment it came from (ElasticArm's and
        FrictionArm's are both 13 long); wherever a controller meets an environment (lc-eval's
        rollouts, the residual wrappers, the Floquet estimate) this check runs.
        """
        try:
            env_id = plant_of(env).id
        except TypeError:
            env_id = repr(env)
        if env_id != self.env_id:
            raise ValueError(f"{self.name} was built for {self.env_id}, not for {env_id}")
        if hasattr(env, "unwrapped"):
            check_unwrapped_spaces(env, self.name)
        if env.observation_space.shape != self.observation_space.shape:
            raise ValueError(f"{self.name} was built for {self.env_id}'s observations {self.observation_space.shape}, "
                             f"not for {env.observation_space.shape} (a residual environment's?)")

    # --- Stable-Baselines3 policy interface -------------------------------------------------

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3-style prediction for one observation (obs_dim,) or a batch (n_envs, obs_dim)."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        starts = np.zeros(len(batch), bool) if episode_start is None else np.asarray(episode_start, bool).reshape(-1)
        while len(self._batch) < len(batch):  # one controller state per sub-environment
            starts[len(self._batch)] = True
            self._batch.append(self._fresh_copy())
        actions = np.empty((len(batch), len(self.action_low)), dtype=np.float32)
        for i, o in enumerate(batch):
            ctrl = self._batch[i]
            if starts[i]:
                ctrl.reset(o)
            actions[i] = ctrl.act(o)
        return (actions[0] if single else actions), state

    def _fresh_copy(self) -> AnalyticController:
        if self.adaptation is not None or self.drive is not None:  # the model changes with the episode's estimate
            clone = copy.deepcopy(self)
            clone._batch = []
            return clone
        # models and scratch data are shared (used one call at a time); reset() allocates
        # the internal state anew
        clone = copy.copy(self)
        clone._batch = []
        return clone

    # --- helpers ----------------------------------------------------------------------------

    def split(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """The observation as named parts (``q``, ``qdot``, ..., ``H_d``)."""
        return {k: obs[s] for k, s in self.obs_slices.items()}
