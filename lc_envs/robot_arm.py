"""Paper F's task on any fixed-base robot arm from its URDF (``lc_envs/Arm-v0``).

The robot is a catalogue name or a URDF path (:mod:`lc_envs.robots`); the joints that take
part move, the others are locked. The plant is generated from the same reduced Pinocchio
model the controllers use (:mod:`lc_envs.robots.mjcf`), with the URDF's joint limits, joint
friction (``<dynamics damping friction>``, or given) and torque limits (``effort``, or given).
The constraint is declared from a vocabulary of terms (:mod:`lc_envs.constraint_spec`), the
energy is Paper F's with the virtual potential U = ½ k_n ‖q − q_d‖².

Defaults that follow from the robot, stated once:

- q_d: the catalogue's ready pose, or the middle of each joint's limits (0 without limits);
- the constraint: Paper F (27) about q_d with the first joint free and the second coupled
  to it with factor 1 (:func:`~lc_envs.constraint_spec.default_spec`);
- k_n = Λn(q̄) ω² with ω = 2π / :data:`DEFAULT_PERIOD`: the small oscillation along the
  submanifold has that period whatever the robot's size (Λn = Z M Zᵀ, the nullspace
  inertia), or a longer one where the motors could not drive it (:func:`default_frequency`);
- H_d = ½ k_n (:data:`DEFAULT_AMPLITUDE`)²: an amplitude of 0.1 rad along the submanifold,
  FrictionArm's at its defaults;
- energy_weight = 1/H_d², FrictionArm's 25 J⁻² at 0.2 J.

The environment is documented in the form of Gymnasium's MuJoCo v5 environments in
:class:`RobotArmEnv`.
"""

from __future__ import annotations

import dataclasses
import warnings

import mujoco
import numpy as np

from lc_envs.config import EnvConfig
from lc_envs.constrained_minimum import ConstrainedMinimizer
from lc_envs.constraint_spec import build_constraint
from lc_envs.constraints import Constraint
from lc_envs.dynamics import RigidBodyModel
from lc_envs.friction_arm import FrictionArmEnv
from lc_envs.nullspace import nullspace_base
from lc_envs.potentials import QuadraticPotential
from lc_envs.robots import ArmDescription, compile_arm
from lc_envs.schedule import EnergySchedule
from lc_envs.tasks import LimitCycleTask
from lc_envs.validation import as_scalar, as_vector

__all__ = ["DEFAULT_AMPLITUDE", "DEFAULT_PERIOD", "RobotArmConfig", "RobotArmEnv", "RobotConfig", "RobotPlant",
           "DAMPING_STEP_LIMIT", "LIMIT_MARGIN", "TORQUE_SHARE", "check_gravity_torque", "default_frequency",
           "friction_work", "nullspace_inertia", "stiffness_along"]

#: period [s] of the small oscillation along the submanifold that the default k_n gives
DEFAULT_PERIOD = 0.5
#: amplitude [rad] along the submanifold of the default H_d
DEFAULT_AMPLITUDE = 0.1
#: the share of each motor's torque left after gravity at q̄ that the default oscillation may
#: take: on Arm-v0 (a smaller share slows the cycle, and the friction then stops TALOS' arm on
#: one start in five at ½), and on ElasticJointArm-v0, whose torque loop needs more headroom
#: (at ¾ Baxter's arm misses 1e-3 rad of constraint error): docs/robots.md
TORQUE_SHARE = {"rigid": 0.75, "elastic": 0.5}
#: distance [rad] from a joint limit below which q̄ warns
LIMIT_MARGIN = 0.2
#: (fastest damping rate) x (physics step) above which a plant warns: RK4's stability bound on
#: the real axis is 2.79
DAMPING_STEP_LIMIT = 2.0


@dataclasses.dataclass
class RobotConfig(EnvConfig):
    """The keywords every robot-arm plant takes (on top of :class:`~lc_envs.config.EnvConfig`);
    n is the number of moving joints. None: the default the module docstring states.

    Attributes:
        robot: a catalogue name (``panda``, ``ur5``, ``talos_left_arm``, ``so101``; needs the
            ``[robots]`` extra) or the path of a URDF file.
        joints: the moving joints, base to tip (None: the catalogue's, or every revolute
            joint of the URDF).
        locked: angles [rad] of locked joints by name (others: the middle of their limits).
        q_d: the configuration the task is built about [rad], n values within the joint
            limits: the virtual potential's minimum (Arm), the springs' equilibrium q*
            (ElasticJointArm).
        constraint: the constraint spec, a list of terms (:mod:`lc_envs.constraint_spec`).
        torque_limit: [N m], one or n values (None: the URDF's effort limits).
    """

    robot: str = "panda"
    joints: list | None = None
    locked: dict | None = None
    q_d: list | None = None
    constraint: list | None = None
    H_d: float | list | None = None
    episode_seconds: float = 20.0
    energy_weight: float | None = None
    constraint_weight: float = 400.0
    effort_weight: float = 1e-3
    torque_limit: float | list | None = None

    def validate(self) -> None:
        # H_d and the energy weight may follow from the robot: placeholders until derive_energy()
        self._derived = {name for name in ("H_d", "energy_weight") if getattr(self, name) is None}
        for name in self._derived:
            setattr(self, name, 1.0)
        super().validate()

    def resolve(self, arm: ArmDescription) -> None:
        """Fill in the defaults that come from the robot and check q_d and the torque limits."""
        n = len(arm.joint_names)
        if self.q_d is None:
            if arm.entry is not None and self.joints is None:
                self.q_d = list(arm.entry.q_d)
            else:
                self.q_d = [0.5 * (lo + hi) if np.isfinite(lo) and np.isfinite(hi) else 0.0
                            for lo, hi in zip(arm.lower, arm.upper, strict=True)]
        self.q_d = as_vector(self.q_d, n, "q_d")
        for i, name in enumerate(arm.joint_names):
            if not arm.lower[i] <= self.q_d[i] <= arm.upper[i]:
                raise ValueError(f"q_d[{i}] = {self.q_d[i]:g} rad is outside the limits of joint {name!r} "
                                 f"[{arm.lower[i]:g}, {arm.upper[i]:g}]")
        if self.torque_limit is None:
            missing = [name for name, e in zip(arm.joint_names, arm.effort, strict=True) if not np.isfinite(e)]
            if missing:
                raise ValueError(f"torque_limit: the URDF gives no effort limit for {', '.join(missing)}; pass torque_limit")
            self.torque_limit = arm.effort.tolist()
        self.torque_limit = as_vector(self.torque_limit, n, "torque_limit", low=0.0, low_inclusive=False)

    def adopt(self, described: RobotConfig) -> None:
        """Take the defaults that follow from the robot from the configuration of its description
        (:attr:`~lc_envs.base_env.LimitCycleEnv.nominal`): a plant with plant options set has the
        task of the robot as described, not one derived from what its controllers do not know."""
        for name in self._derived:
            setattr(self, name, getattr(described, name))
        self.schedule = described.schedule
        self._derived = set()

    def derive_energy(self, stiffness_along: float) -> None:
        """H_d = ½ k (0.1 rad)² with k the potential's stiffness along the submanifold [N m/rad],
        and the energy weight 1/H_d², where they follow from the robot."""
        if "H_d" in self._derived:
            self.H_d = 0.5 * stiffness_along * DEFAULT_AMPLITUDE**2
            self.schedule = EnergySchedule(self.H_d)
        if "energy_weight" in self._derived:
            self.energy_weight = 1.0 / self.schedule(0.0) ** 2


@dataclasses.dataclass
class RobotArmConfig(RobotConfig):
    """Keyword arguments of RobotArmEnv (on top of :class:`RobotConfig`).

    Attributes:
        k_n: stiffness of the virtual potential [N m/rad] (> 0).
        mass_scale: factor on every link mass and inertia of the plant (one or n, > 0).
        viscous_friction: f_v [N m s/rad], one or n values >= 0 (None: the URDF's damping).
        coulomb_friction: f_c [N m], one or n values >= 0 (None: the URDF's friction).
    """

    k_n: float | None = None
    mass_scale: float | list = 1.0
    viscous_friction: float | list | None = None
    coulomb_friction: float | list | None = None

    def validate(self) -> None:
        super().validate()
        if self.k_n is not None:
            self.k_n = as_scalar(self.k_n, "k_n", low=0.0, low_inclusive=False)

    def adopt(self, described: RobotArmConfig) -> None:
        if self.k_n is None:
            self.k_n = described.k_n
        super().adopt(described)

    def validate_dims(self, n: int) -> None:
        self.mass_scale = as_vector(self.mass_scale, n, "mass_scale", low=0.0, low_inclusive=False)
        for name in ("viscous_friction", "coulomb_friction"):
            value = getattr(self, name)
            if value is not None:
                setattr(self, name, as_vector(value, n, name, low=0.0))


def check_gravity_torque(model: RigidBodyModel, q: np.ndarray, torque_limit: np.ndarray) -> None:
    """Raise ValueError if a motor cannot hold the arm against gravity at q (g_i(q) > limit_i)."""
    g = model.gravity(q)
    for name, gi, limit in zip(model.joint_names, g, torque_limit, strict=True):
        if abs(gi) > limit:
            raise ValueError(f"torque_limit: joint {name!r} needs {abs(gi):.3g} N m to hold the arm against gravity "
                             f"at the equilibrium, above its limit of {limit:.3g} N m (raise torque_limit, or choose "
                             "another q_d)")


class RobotPlant:
    """The plant-source hooks of :class:`~lc_envs.base_env.LimitCycleEnv` for a robot from its
    URDF, shared by the robot-arm plants (a mixin before the plant class)."""

    def _plant_source(self) -> str:
        cfg = self.config
        #: the robot: its reduced Pinocchio model, joints, limits and visuals
        self.arm = ArmDescription(cfg.robot, cfg.joints, cfg.locked)
        cfg.resolve(self.arm)
        return self.arm.urdf_path

    def _camera_names(self) -> tuple[str, ...]:
        return ("side", "track")

    def _rigid_body_model(self, model: mujoco.MjModel) -> RigidBodyModel:
        return RigidBodyModel(self.arm.model, model)

    def _task_point(self, constraint: Constraint, potential) -> np.ndarray:
        """q̄: q_d where the constraint holds there, else the potential's constrained minimum;
        checked against the joint limits and the torque limits (gravity)."""
        model, q_d = self.dynamics, self.config.q_d
        q_bar = q_d
        if np.linalg.norm(constraint.value(model, q_d)) > 1e-10:
            q_bar = ConstrainedMinimizer(model, constraint).solve(potential, q_d)
        for i, name in enumerate(self.link_joints):
            if not self.arm.lower[i] <= q_bar[i] <= self.arm.upper[i]:
                raise ValueError(f"constraint: its point nearest q_d puts joint {name!r} at {q_bar[i]:g} rad, outside "
                                 f"its limits [{self.arm.lower[i]:g}, {self.arm.upper[i]:g}]")
            margin = min(q_bar[i] - self.arm.lower[i], self.arm.upper[i] - q_bar[i])
            if margin < LIMIT_MARGIN:
                warnings.warn(f"q_d: joint {name!r} sits {margin:.3g} rad from its limit; the oscillation "
                              f"({DEFAULT_AMPLITUDE} rad along the submanifold by default) and the random starts "
                              "will reach the hard stop", stacklevel=5)
        check_gravity_torque(model, q_bar, self.torque_limit)
        return q_bar


def _unit_base(model: RigidBodyModel, constraint: Constraint, q: np.ndarray) -> np.ndarray:
    return nullspace_base(constraint.value_jacobian(model, q)[1])[0]


def nullspace_inertia(model: RigidBodyModel, constraint: Constraint, q: np.ndarray) -> float:
    """Λn = Z M Zᵀ [kg m^2] at q, with the unit nullspace base Z."""
    z = _unit_base(model, constraint, q)
    return float(z.dot(model.mass_matrix(q)).dot(z))


def stiffness_along(model: RigidBodyModel, constraint: Constraint, q: np.ndarray, hessian: np.ndarray) -> float:
    """Z ∇²U Zᵀ [N m/rad] at q, the potential's stiffness along the unit nullspace base Z."""
    z = _unit_base(model, constraint, q)
    return float(z.dot(hessian).dot(z))


def default_frequency(model: RigidBodyModel, constraint: Constraint, q: np.ndarray, torque_limit: np.ndarray,
                      share: float) -> float:
    """ω [rad/s] of the default oscillation about q: 2π / DEFAULT_PERIOD, or lower where the
    motors cannot drive it. An oscillation of amplitude A = DEFAULT_AMPLITUDE along the unit
    nullspace base Z at ω needs a restoring torque Λn ω² A |Z_i| on joint i; it may take
    ``share`` (:data:`TORQUE_SHARE`) of what gravity leaves, ω² ≤ share (τ_max,i − |g_i(q)|) / (Λn A |Z_i|)."""
    z = _unit_base(model, constraint, q)
    spare = np.asarray(torque_limit) - np.abs(model.gravity(q))
    moving = np.abs(z) > 1e-9
    limit = share * spare[moving] / (nullspace_inertia(model, constraint, q) * DEFAULT_AMPLITUDE * np.abs(z[moving]))
    return float(min(2.0 * np.pi / DEFAULT_PERIOD, np.sqrt(limit.min())))


def friction_work(model: RigidBodyModel, constraint: Constraint, q: np.ndarray, k: float, h_d: float,
                  viscous: np.ndarray, coulomb: np.ndarray) -> tuple[float, float]:
    """(Coulomb, viscous) work [J] of the joint friction over one period of the small
    oscillation at energy ``h_d`` about q along the unit nullspace base Z, q_i = q_i + Z_i A sin ωt
    with ½ k A² = h_d and ω² = k / Λn: 4 A Σ f_c,i |Z_i| and π ω A² Σ f_v,i Z_i². The Coulomb
    share of h_d falls as 1/A, the viscous one does not depend on A."""
    z = _unit_base(model, constraint, q)
    amplitude = np.sqrt(2.0 * h_d / k)
    omega = np.sqrt(k / nullspace_inertia(model, constraint, q))
    return (4.0 * amplitude * float(np.abs(z).dot(coulomb)),
            np.pi * omega * amplitude**2 * float((z * z).dot(viscous)))


class RobotArmEnv(RobotPlant, FrictionArmEnv):
    """Paper F's limit-cycle task on a robot arm from its URDF.

    ## Description
    The joints of a robot description that take part (``joints``, the others locked) with a
    motor each, the URDF's joint limits and joint friction, no contacts. The task is a
    constraint declared from terms (``constraint``; by default Paper F (27) about q_d: the
    first joint free, the second coupled to it, every other joint held) and Paper F's energy
    with U = ½ k_n ‖q − q_d‖²; the defaults that follow from the robot are listed in
    :mod:`lc_envs.robot_arm`. ``friction-lc`` and ``rigid-lc`` apply (their default gains:
    :mod:`lc_envs.plants`).

    ## Action Space
    ``Box(-torque_limit, torque_limit, (n,), float32)``: the joint torques τ [N m] (default
    limits: the URDF's ``effort``), clipped to the limit and applied in float64.

    ## Observation Space
    ``Box(-inf, inf, (2n + 1,), float64)``: ``q`` [0:n] [rad], ``qdot`` [n:2n] [rad/s],
    ``H_d`` [2n] [J], as FrictionArm's.

    ## Rewards
    As FrictionArm's (:mod:`lc_envs.reward`), with the energy weight 1/H_d² by default.

    ## Starting State
    As FrictionArm's: ``"paper"`` 0.1 rad along the submanifold and 0.05 off it (in units of
    x; exactly for joint terms, to first order for frame terms), ``"equilibrium"`` at rest at
    q̄, ``"random"`` 0.08 to 0.15 rad along it (brought back onto the submanifold for frame
    terms) plus noise of std ``reset_noise_scale``.

    ## Episode End
    Termination: never. Truncation: after ``episode_seconds`` (default 20 s), or when the
    simulation diverges (the reason in ``info``).

    ## Arguments
    The keywords of :class:`RobotArmConfig`, :class:`RobotConfig` and :class:`~lc_envs.config.EnvConfig`, and
    ``render_mode``, ``width``, ``height``, ``camera_name`` (``"side"``, ``"track"`` or None).

    ## Version History
    - v0: initial version.
    """

    config_class = RobotArmConfig

    def _compile_model(self) -> mujoco.MjModel:
        return compile_arm(self.arm, self.config.q_d, timestep=self._physics_dt or 1e-3)

    def _build_task(self) -> LimitCycleTask:
        cfg = self.config
        if self.plant_kwargs:
            cfg.adopt(self.nominal.config)
        model = self.dynamics
        constraint = build_constraint(cfg.constraint, model, cfg.q_d)
        q_bar = self._task_point(constraint, QuadraticPotential(1.0, cfg.q_d))
        if cfg.k_n is None:
            omega = default_frequency(model, constraint, q_bar, self.torque_limit, TORQUE_SHARE["rigid"])
            cfg.k_n = nullspace_inertia(model, constraint, q_bar) * omega**2
        cfg.derive_energy(cfg.k_n)
        self._check_damping(q_bar)
        self._check_friction_share(constraint, q_bar)
        return LimitCycleTask(model, constraint, QuadraticPotential(cfg.k_n, cfg.q_d), q_bar, cfg.schedule)

    def _check_friction_share(self, constraint: Constraint, q: np.ndarray) -> None:
        """Warn where the description's friction takes more than H_d per period of the default
        cycle: friction-lc compensates it from its prior (``friction_prior="description"``, the
        default here), but Paper F's zero prior would have to learn all of it, and friction
        beyond the description's is left to the adaptation at that rate.

        The defaults of amplitude and period do not follow the friction: with the prior every
        arm measured reaches the cycle at the default amplitude, the flying arm at 10.6 H_d per
        period included, and three times the amplitude helps only the zero prior (which then
        moves but ends 2-5 % off H_d) and not twice the described Coulomb friction (docs/robots.md)."""
        if self.plant_kwargs:  # the description's plant warns
            return
        h_d = self.config.schedule(0.0)
        if h_d <= 0.0:
            return
        coulomb, viscous = friction_work(self.dynamics, constraint, q, self.config.k_n, h_d,
                                         self.viscous_friction, self.coulomb_friction)
        if coulomb + viscous > h_d:
            warnings.warn(
                f"friction: the robot's friction takes {(coulomb + viscous) / h_d:.2g} H_d per period of the cycle "
                f"(Coulomb {coulomb / h_d:.2g}, viscous {viscous / h_d:.2g}; H_d = {h_d:.3g} J): friction-lc "
                "compensates the friction the description states from its first tick (friction_prior='description'); "
                "with friction_prior='zero' (Paper F) it would have to learn it and can stall; a larger H_d lowers the "
                "Coulomb share", stacklevel=5)

    def _check_damping(self, q: np.ndarray) -> None:
        """Warn where the plant's viscous friction is faster than MuJoCo's explicit RK4
        integrates at the physics step: the simulation may diverge (the episode then ends with
        ``truncated=True``; the joints' Coulomb friction can keep it tame). The rate is the
        largest eigenvalue of M⁻¹ diag(f_v) at q, not f_v,i / M_ii: on iCub's arm the coupled
        links are damped twice as fast as any joint alone (3.9e3 against 1.9e3 1/s)."""
        dt = self.model.opt.timestep
        chol = np.linalg.cholesky(self.dynamics.mass_matrix(q))
        root = np.sqrt(self.viscous_friction)
        # the eigenvalues of M⁻¹ D are those of D½ M⁻¹ D½ (symmetric), with M⁻¹ from the Cholesky factor
        scaled = np.linalg.solve(chol, np.diag(root))
        rates, modes = np.linalg.eigh(scaled.T.dot(scaled))
        if rates[-1] * dt > DAMPING_STEP_LIMIT:
            i = int(np.argmax(np.abs(modes[:, -1])))
            warnings.warn(
                f"viscous_friction: the arm's viscous friction damps it at {rates[-1]:.3g} 1/s (its fastest mode, mostly "
                f"joint {self.link_joints[i]!r}: f_v = {self.viscous_friction[i]:g} N m s/rad), faster than RK4 integrates "
                f"at physics_dt = {dt:g} s: the simulation may diverge; a smaller physics_dt (a divisor of control_dt) "
                "or viscous_friction helps", stacklevel=5)
