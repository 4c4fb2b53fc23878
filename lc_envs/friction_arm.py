"""FrictionArm-v0: a fully actuated 6-DoF arm with joint friction, Paper F's experiment.

Plant (MuJoCo, ``assets/friction_arm.xml``, TORO-inspired): M q̈ + C q̇ + g = τ + τ_f with
viscous and Coulomb joint friction τ_f = −f_v q̇ − f_c sgn(q̇), i.e. F(26) with
τ_f = Y π, Y = [diag(q̇), diag(sgn q̇)], π = −[f_v; f_c] ≤ 0.

Task (Paper F Sec. IV): the constraint F(27), every joint held at q_d except the shoulder
pitch q1 and the elbow q4, which is coupled to it, q4 − q_d,4 = c (q1 − q_d,1) with c = 5:
a handshake-like oscillation. Energy F(14) with U = ½ k_n ‖q − q_d‖², k_n = 40 N m/rad.

Choices the paper leaves open:

- q_d = (0, −0.15, 0, −1.3, 0, 0) rad: upper arm hanging slightly abducted, forearm
  pointing forward (a handshake posture; q_d,1 = 0 as in the paper);
- default friction f_v = 0.25 N m s/rad and f_c = 0.25 N m on every joint, a level at which
  the uncompensated controller with K_H = 5 s/rad² cannot sustain the oscillation at
  H_d = 0.2 J while the adaptive one can (README, friction sweep);
- ``initial_state="paper"``: displaced along the submanifold by s0 = 0.1 rad
  (½ k_n s0² = 0.2 J), and off it by 0.05 rad in every constraint coordinate (the
  smallest joint offset that does it, orthogonal to Z), at rest; H(0) = 0.40 J;
- ``initial_state="random"``: 0.08 to 0.15 rad (uniform, either direction) along the
  submanifold, so that the arm starts with ½ k_n s² ≥ 0.13 J and is not held by stiction,
  plus Gaussian noise of std ``reset_noise_scale`` on q and q̇.

Observation (float64, 13): ``q`` [0:6] rad, ``qdot`` [6:12] rad/s, ``H_d`` [12] J.
Action: joint torques τ [N m], Box(±torque_limit) (default ±100 N m).
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import mujoco
import numpy as np

from lc_envs.base_env import EnvConfig, LimitCycleEnv
from lc_envs.constraints import JointCoupling
from lc_envs.nullspace import nullspace_base
from lc_envs.potentials import QuadraticPotential
from lc_envs.registration import FRICTION_ARM
from lc_envs.tasks import LimitCycleTask
from lc_envs.validation import as_scalar, as_vector

__all__ = ["FrictionArmConfig", "FrictionArmEnv"]

DEFAULT_Q_D = (0.0, -0.15, 0.0, -1.3, 0.0, 0.0)
ELBOW = 3  # index of q4, the joint coupled to q1
PAPER_START_ALONG = 0.1  # rad along the submanifold
PAPER_START_OFF = 0.05  # rad in every constraint coordinate
RANDOM_START_ALONG = (0.08, 0.15)  # rad along the submanifold, either direction


@dataclasses.dataclass
class FrictionArmConfig(EnvConfig):
    """Keyword arguments of FrictionArm-v0 (on top of :class:`~lc_envs.base_env.EnvConfig`).

    Attributes:
        mass_scale: factor on every link mass and inertia of the plant (one or six, > 0).
        viscous_friction: f_v [N m s/rad], one or six values >= 0 (None: 0.25).
        coulomb_friction: f_c [N m], one or six values >= 0 (None: 0.25).
        q_d: desired configuration [rad], six values.
        coupling: the factor c of q_c = c (q1 − q_d,1) on the elbow [rad/rad].
        k_n: stiffness of the virtual potential [N m/rad].
    """

    H_d: float | list = 0.2
    episode_seconds: float = 30.0
    torque_limit: float | list = 100.0
    energy_weight: float = 25.0
    constraint_weight: float = 400.0
    effort_weight: float = 1e-3
    mass_scale: float | list = 1.0
    viscous_friction: float | list | None = None
    coulomb_friction: float | list | None = None
    q_d: list = DEFAULT_Q_D
    coupling: float = 5.0
    k_n: float = 40.0

    def validate(self) -> None:
        super().validate()
        n = 6
        self.mass_scale = as_vector(self.mass_scale, n, "mass_scale", low=0.0, low_inclusive=False)
        for name in ("viscous_friction", "coulomb_friction"):
            value = getattr(self, name)
            if value is not None:
                setattr(self, name, as_vector(value, n, name, low=0.0))
        self.q_d = as_vector(self.q_d, n, "q_d", low=-np.pi, high=np.pi)
        self.coupling = as_scalar(self.coupling, "coupling")
        self.k_n = as_scalar(self.k_n, "k_n", low=0.0, low_inclusive=False)


class FrictionArmEnv(LimitCycleEnv):
    """Paper F's friction-compensation task on a TORO-inspired arm. See the module docstring."""

    env_id = FRICTION_ARM
    xml_file = "friction_arm.xml"
    config_class = FrictionArmConfig
    link_joints = ("q1", "q2", "q3", "q4", "q5", "q6")
    default_camera_config: ClassVar[dict] = {"distance": 2.2, "elevation": -10.0, "azimuth": 125.0,
                                             "lookat": np.array([0.1, -0.2, 1.0])}
    _obs_slices: ClassVar[dict[str, slice]] = {"q": slice(0, 6), "qdot": slice(6, 12), "H_d": slice(12, 13)}

    @property
    def obs_slices(self) -> dict[str, slice]:
        return dict(self._obs_slices)

    # --- plant ------------------------------------------------------------------------------

    def _apply_plant_overrides(self, model: mujoco.MjModel) -> None:
        cfg = self.config
        dofs = [model.joint(j).dofadr[0] for j in self.link_joints]
        for i, joint in enumerate(self.link_joints):
            body = model.jnt_bodyid[model.joint(joint).id]
            model.body_mass[body] *= cfg.mass_scale[i]
            model.body_inertia[body] *= cfg.mass_scale[i]
        if cfg.viscous_friction is not None:
            model.dof_damping[dofs] = cfg.viscous_friction
        if cfg.coulomb_friction is not None:
            model.dof_frictionloss[dofs] = cfg.coulomb_friction
        #: f_v [N m s/rad] and f_c [N m] of the plant
        self.viscous_friction = model.dof_damping[dofs].copy()
        self.coulomb_friction = model.dof_frictionloss[dofs].copy()

    @property
    def friction_parameters(self) -> np.ndarray:
        """The plant's π of τ_f = Y(q̇) π, Y = [diag(q̇), diag(sgn q̇)]: π = −[f_v; f_c]."""
        return -np.concatenate([self.viscous_friction, self.coulomb_friction])

    def physical_energy(self) -> float:
        q, qdot = self.link_state()
        return self.dynamics.kinetic_energy(q, qdot) + self.dynamics.potential_energy(q)

    def _motor_dofs(self) -> np.ndarray:
        return self.link_dofs

    def _state_address(self, key: str) -> tuple[np.ndarray, bool]:
        return {"q": (self.link_qpos, False), "qdot": (self.link_dofs, True)}[key]

    # --- task -------------------------------------------------------------------------------

    def _build_task(self) -> LimitCycleTask:
        cfg = self.config
        constraint = JointCoupling(cfg.q_d, ELBOW, cfg.coupling)
        return LimitCycleTask(self.dynamics, constraint, QuadraticPotential(cfg.k_n, cfg.q_d), cfg.q_d,
                              cfg.schedule)

    def _initial_state(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        qpos, qvel = np.zeros(self.model.nq), np.zeros(self.model.nv)
        constraint = self.task.constraint
        z, _ = nullspace_base(constraint.A)
        q_d = self.config.q_d
        if name == "paper":
            off = np.linalg.lstsq(constraint.A, np.full(constraint.dim, PAPER_START_OFF), rcond=None)[0]
            q = q_d + PAPER_START_ALONG * z + off
        elif name == "equilibrium":
            q = q_d.copy()
        else:
            rng, sigma = self.np_random, self.config.reset_noise_scale
            along = rng.choice([-1.0, 1.0]) * rng.uniform(*RANDOM_START_ALONG)
            q = q_d + along * z + sigma * rng.standard_normal(6)
            qvel[self.link_dofs] = sigma * rng.standard_normal(6)
        qpos[self.link_qpos] = q
        return qpos, qvel
