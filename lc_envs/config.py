"""The keyword arguments every plant takes, validated: :class:`EnvConfig`."""

from __future__ import annotations

import dataclasses
import os
from importlib import resources
from typing import Any

from lc_envs.plant_edits import as_payload
from lc_envs.schedule import EnergySchedule
from lc_envs.validation import as_integer, as_scalar, check_keys

__all__ = ["INITIAL_STATES", "MIN_TIMESTEP", "EnvConfig", "MjcfConfig"]

INITIAL_STATES = ("paper", "equilibrium", "random")
#: the smallest control or physics time step accepted [s]
MIN_TIMESTEP = 1e-6


@dataclasses.dataclass
class EnvConfig:
    """Keyword arguments common to every plant (units in brackets).

    Attributes:
        H_d: desired energy [J]: a number, or a schedule ``[[time, H_d], ...]``.
        control_dt: control period [s], the time of one ``step``.
        physics_dt: MuJoCo timestep [s] (None: the MJCF file's); control_dt must be a
            whole multiple of it.
        episode_seconds: episode length [s].
        initial_state: ``"paper"`` (the paper's start, off the submanifold),
            ``"equilibrium"`` (at rest in the task's equilibrium) or ``"random"`` (seeded,
            near the submanifold; see the environment's docstring).
        reset_noise_scale: scale of the random start [rad, rad/s] (a position drawn beyond a
            joint's hard stop starts at the stop).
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
        payload: a tool payload the description lacks, ``{"mass": kg, "offset": [x, y, z] m}`` (or
            ``"mass_ratio"`` instead of ``"mass"``: that many times the last link's mass):
            a point mass at that offset from the last link's centre of mass, in the link's body
            frame (:mod:`lc_envs.plant_edits`); a plant option.
        com_offset: displacements [m] of the links' centres of mass from the description's, n
            rows of 3 (body frames), or one [x, y, z] for the last link; a plant option.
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
    payload: dict | None = None
    com_offset: list | None = None

    @classmethod
    def from_kwargs(cls, env_name: str, kwargs: dict[str, Any]) -> EnvConfig:
        """The configuration of keyword arguments, validated (``env_name`` for the messages)."""
        check_keys(kwargs, [f.name for f in dataclasses.fields(cls)], f"keyword argument(s) for {env_name}")
        config = cls(**kwargs)
        config.validate()
        return config

    def validate(self) -> None:
        """Check every field that does not depend on the model; raise ValueError naming the
        field and its accepted range."""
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
        if self.action_delay * self.control_dt >= self.episode_seconds:
            # the motors would apply nothing but the zero torque before the first action, all episode
            raise ValueError(f"action_delay must be shorter than the episode: {self.action_delay} control periods "
                             f"are {self.action_delay * self.control_dt:g} s, episode_seconds is "
                             f"{self.episode_seconds:g} s")
        self.payload = as_payload(self.payload)

    def validate_dims(self, n: int) -> None:
        """Check the per-joint fields against the n link joints of the compiled model (after
        :meth:`validate`; the plants' configurations add theirs)."""


@dataclasses.dataclass
class MjcfConfig(EnvConfig):
    """The keywords of a plant simulated from an MJCF file.

    Attributes:
        xml_file: the plant's MJCF file: a file name among the package's assets
            (``lc_envs/assets``) or a path.
    """

    xml_file: str = ""

    def validate(self) -> None:
        if not isinstance(self.xml_file, str) or not self.xml_file:
            raise ValueError(f"xml_file must be the name or path of an MJCF file, got {self.xml_file!r}")
        super().validate()

    @property
    def xml_path(self) -> str:
        """The MJCF file's path: ``xml_file`` itself if it names a file, else the package asset."""
        if os.path.isfile(self.xml_file):
            return os.path.abspath(self.xml_file)
        asset = resources.files("lc_envs") / "assets" / self.xml_file
        if not asset.is_file():
            raise ValueError(f"xml_file must name an MJCF file (a path, or one of the package's assets: "
                             f"{', '.join(sorted(a.name for a in (resources.files('lc_envs') / 'assets').iterdir()))}), "
                             f"got {self.xml_file!r}")
        return str(asset)
