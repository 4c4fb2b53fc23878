"""Paper E's task on any fixed-base robot arm from its URDF, with series-elastic joints
(``lc_envs/ElasticJointArm-v0``).

The robot, its moving joints, the constraint spec and the torque limits are as on
``lc_envs/Arm-v0`` (:mod:`lc_envs.robot_arm`); every moving joint is driven through a
spring K_i by a motor of inertia B_i, Paper E's model E(3), built like ElasticArm's (rotors
on their own hinges, tied to the links by tendon springs; :mod:`lc_envs.robots.mjcf`). The
energy is Paper E's with the physical potential U(η_d, q) = U_g(q) + ½ (η_d − q)ᵀ K (η_d − q),
η_d = q* + K⁻¹ g(q*), so that q* = q_d (on the submanifold) is where the springs hold the arm.

Defaults that follow from the robot:

- K_i = M_ii(q*) ω² + Σ_j |∂g_i/∂q_j(q*)| with ω of :func:`~lc_envs.robot_arm.default_frequency`
  (2π / 0.5 s where the motors can drive it): each link on its spring oscillates at about
  ω, and the springs outweigh gravity's negative stiffness (assumption (5));
- B_i = :data:`MOTOR_INERTIA_RATIO` M_ii(q*) (Paper E's motors are 0.2 to 0.6 times their
  links' inertia);
- H_d = ½ (Z ∇²U Zᵀ)(0.1 rad)², the energy weight 1/H_d².
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from lc_envs.constraint_spec import build_constraint
from lc_envs.dynamics import RigidBodyModel
from lc_envs.elastic_arm import ElasticArmEnv, SeriesElasticOptions
from lc_envs.friction_arm import paper_start
from lc_envs.potentials import ElasticPotential
from lc_envs.robot_arm import TORQUE_SHARE, RobotConfig, RobotPlant, default_frequency, stiffness_along
from lc_envs.robots import compile_arm
from lc_envs.tasks import LimitCycleTask
from lc_envs.validation import as_vector

__all__ = ["MOTOR_INERTIA_RATIO", "ElasticRobotArmConfig", "ElasticRobotArmEnv"]

#: default motor inertia B_i as a fraction of the link's M_ii(q*)
MOTOR_INERTIA_RATIO = 0.3


@dataclasses.dataclass
class ElasticRobotArmConfig(SeriesElasticOptions, RobotConfig):
    """Keyword arguments of ElasticRobotArmEnv (on top of :class:`~lc_envs.robot_arm.RobotConfig`
    and the plant options of :class:`~lc_envs.elastic_arm.SeriesElasticOptions`).

    Attributes:
        stiffness: joint stiffness K [N m/rad], one or n values > 0 (None: the module's default).
        motor_inertia: motor inertia B [kg m^2], one or n values > 0 (None: the module's default).
    """

    stiffness: float | list | None = None
    motor_inertia: float | list | None = None

    def validate_dims(self, n: int) -> None:
        for name in ("stiffness", "motor_inertia"):
            value = getattr(self, name)
            if value is not None:
                setattr(self, name, as_vector(value, n, name, low=0.0, low_inclusive=False))
        self.validate_elastic(n)


class ElasticRobotArmEnv(RobotPlant, ElasticArmEnv):
    """Paper E's limit-cycle task on a robot arm from its URDF with series-elastic joints.

    ## Description
    The moving joints of a robot description (``joints``, the others locked), each driven
    through a linear spring K_i by a motor of inertia B_i (E(3)), the URDF's joint limits,
    no joint friction, no contacts. The task is the constraint declared from terms
    (``constraint``, default as on ``lc_envs/Arm-v0``) and Paper E's energy E(14) with the
    controller state at its set point η_d (:mod:`lc_envs.elastic_robot_arm`).
    ``elastic-lc`` and ``cascaded`` apply.

    ## Action Space
    ``Box(-torque_limit, torque_limit, (n,), float32)``: the motor torques τ_m [N m]
    (default limits: the URDF's ``effort``).

    ## Observation Space
    ``Box(-inf, inf, (4n + 1,), float64)``: ``q``, ``qdot``, ``theta``, ``theta_dot`` (n
    each) and ``H_d``, as ElasticArm's.

    ## Rewards
    As ElasticArm's (:mod:`lc_envs.reward`), with the energy weight 1/H_d² by default.

    ## Starting State
    ``"paper"``: Paper F's start (:func:`~lc_envs.friction_arm.paper_start`: 0.1 rad along the
    submanifold from q* and 0.05 off it), at rest and held by the springs; ``"equilibrium"`` and ``"random"`` as ElasticArm's.

    ## Episode End
    Termination: never. Truncation: after ``episode_seconds`` (default 20 s), or when the
    simulation diverges (the reason in ``info``).

    ## Arguments
    The keywords of :class:`ElasticRobotArmConfig`, :class:`~lc_envs.robot_arm.RobotConfig`
    and :class:`~lc_envs.config.EnvConfig`, and ``render_mode``, ``width``, ``height``,
    ``camera_name`` (``"side"``, ``"track"`` or None).

    ## Version History
    - v0: initial version.
    """

    config_class = ElasticRobotArmConfig

    def _compile_model(self) -> mujoco.MjModel:
        cfg = self.config
        q = cfg.q_d
        nominal = RigidBodyModel(self.arm.model, None)  # the plant is still to be generated from it
        inertia = np.diag(nominal.mass_matrix(q)).copy()
        gravity_stiffness = np.abs(nominal.gravity_jacobian(q)).sum(axis=1)
        n = len(q)
        if cfg.stiffness is None:
            constraint = build_constraint(cfg.constraint, nominal, q)
            omega = default_frequency(nominal, constraint, q, np.asarray(cfg.torque_limit), TORQUE_SHARE["elastic"])
        stiffness = (as_vector(cfg.stiffness, n, "stiffness") if cfg.stiffness is not None
                     else inertia * omega**2 + gravity_stiffness)
        motor_inertia = (as_vector(cfg.motor_inertia, n, "motor_inertia") if cfg.motor_inertia is not None
                         else MOTOR_INERTIA_RATIO * inertia)
        return compile_arm(self.arm, q, timestep=self._physics_dt or 5e-4, elastic=(stiffness, motor_inertia))

    def _build_task(self) -> LimitCycleTask:
        cfg = self.config
        if self.plant_kwargs:
            cfg.adopt(self.nominal.config)
        model = self.dynamics
        constraint = build_constraint(cfg.constraint, model, cfg.q_d)
        # q* is where the springs hold the arm: on the submanifold, nearest q_d
        probe = ElasticPotential(model, self.stiffness, self.held_motor_position(cfg.q_d))
        q_star = self._task_point(constraint, probe)
        potential = self._spring_potential(q_star, self.held_motor_position(q_star))
        cfg.derive_energy(stiffness_along(model, constraint, q_star, potential.hessian(q_star)))
        return LimitCycleTask(model, constraint, potential, q_star, cfg.schedule)

    def _paper_start(self) -> np.ndarray:
        return paper_start(self.task.constraint, self.dynamics, self.task.q_bar)
