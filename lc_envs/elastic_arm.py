"""The 3-link elastic-joint arm of Paper E, in the vertical plane (``lc_envs/ElasticArm-v0``).

Plant (MuJoCo, ``assets/elastic_arm.xml``), model E(3):

    M(q) q̈ + C(q, q̇) q̇ + g(q) = K (θ − q)
    B θ̈ + K (θ − q) = τ_m

The environment is documented in the form of Gymnasium's MuJoCo v5 environments in
:class:`ElasticArmEnv`.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import mujoco
import numpy as np
import scipy.optimize

from lc_envs.base_env import LimitCycleEnv
from lc_envs.config import MjcfConfig
from lc_envs.constrained_minimum import ConstrainedMinimizer
from lc_envs.constraints import EndEffectorHeightOrientation, project_to_submanifold
from lc_envs.potentials import ElasticPotential
from lc_envs.tasks import LimitCycleTask
from lc_envs.validation import as_scalar, as_vector

__all__ = ["ElasticArmConfig", "ElasticArmEnv", "SeriesElasticOptions"]

PAPER_START_OFFSET = np.array([0.05, -0.10, 0.15])
RANDOM_START_ALONG = (0.1, 0.3)  # rad along the submanifold, either direction


@dataclasses.dataclass
class SeriesElasticOptions:
    """Plant options of every series-elastic arm: errors of its springs and motors and the link
    friction that Paper E's model E(3) does not have (none reaches a controller's model).

    Attributes:
        stiffness_scale: factor on the plant's spring stiffness K (one or n, > 0).
        motor_inertia_scale: factor on the plant's motor inertia B (one or n, > 0).
        link_viscous_friction: viscous friction on the link joints [N m s/rad], one or n
            values >= 0 (None: the description's, none on the shipped arms).
        link_coulomb_friction: Coulomb friction on the link joints [N m], one or n values >= 0
            (None: the description's).
    """

    stiffness_scale: float | list = 1.0
    motor_inertia_scale: float | list = 1.0
    link_viscous_friction: float | list | None = None
    link_coulomb_friction: float | list | None = None

    def validate_elastic(self, n: int) -> None:
        for name in ("stiffness_scale", "motor_inertia_scale"):
            setattr(self, name, as_vector(getattr(self, name), n, name, low=0.0, low_inclusive=False))
        for name in ("link_viscous_friction", "link_coulomb_friction"):
            value = getattr(self, name)
            if value is not None:
                setattr(self, name, as_vector(value, n, name, low=0.0))


@dataclasses.dataclass
class ElasticArmConfig(SeriesElasticOptions, MjcfConfig):
    """Keyword arguments of ElasticArmEnv (on top of :class:`~lc_envs.config.MjcfConfig`).

    Attributes:
        link_mass: link masses [kg] (None: the MJCF file's, Table I: 5 kg).
        link_inertia: link inertias about the centre of mass [kg m^2] (None: 0.2).
        stiffness: joint stiffness K [N m/rad] (None: 200).
        motor_inertia: motor inertia B [kg m^2] (None: 0.6325).
        constraint_height: z_d of the end effector [m].
        constraint_orientation: ψ_d of the end effector [rad].
        q_star: equilibrium on the submanifold [rad] (None: end effector above the base).
        eta_d: motor-side set point η_d [rad], alternative to ``q_star``
            (then q* = q̄_x(η_d)).
    """

    xml_file: str = "elastic_arm.xml"
    H_d: float | list = 1.0
    torque_limit: float | list = 1000.0
    link_mass: float | list | None = None
    link_inertia: float | list | None = None
    stiffness: float | list | None = None
    motor_inertia: float | list | None = None
    constraint_height: float = 0.8
    constraint_orientation: float = 0.0
    q_star: list | None = None
    eta_d: list | None = None

    def validate(self) -> None:
        super().validate()
        self.constraint_height = as_scalar(self.constraint_height, "constraint_height", low=0.0, high=1.2,
                                           low_inclusive=False)
        self.constraint_orientation = as_scalar(self.constraint_orientation, "constraint_orientation",
                                                low=-np.pi, high=np.pi)
        if self.q_star is not None and self.eta_d is not None:
            raise ValueError("give q_star or eta_d, not both")

    def validate_dims(self, n: int) -> None:
        if n != 3:
            raise ValueError(f"xml_file: ElasticArmEnv's task is Paper E's planar 3-link one, {self.xml_file} has {n} "
                             "link joints (lc_envs/ElasticJointArm-v0 takes any arm)")
        for name in ("link_mass", "link_inertia", "stiffness", "motor_inertia"):
            value = getattr(self, name)
            if value is not None:
                setattr(self, name, as_vector(value, n, name, low=0.0, low_inclusive=False))
        self.validate_elastic(n)
        if self.q_star is not None:
            self.q_star = as_vector(self.q_star, n, "q_star")
        if self.eta_d is not None:
            self.eta_d = as_vector(self.eta_d, n, "eta_d")


class ElasticArmEnv(LimitCycleEnv):
    """Paper E's elastic-joint arm with the limit-cycle task.

    ## Description
    Three links in the vertical plane, each driven through a linear spring K by a motor of
    inertia B (Paper E, Table I). The task (Paper E Sec. V) is a horizontal oscillation of the
    end effector: the submanifold x(q) = 0 with x1 = z_ee − ``constraint_height`` (0.8 m) and
    x2 = ψ − ``constraint_orientation`` (the plate parallel to the floor), and on it the
    energy E(14) with the controller state at its set point,
    H = ½ q̇ᵀM(q)q̇ + U(η_d, q) − U(η_d, q*), U(η, q) = U_g(q) + ½ (η − q)ᵀK(η − q), where
    η_d = q* + K⁻¹g(q*) makes the equilibrium q* the constrained (and unconstrained) minimum
    of U(η_d, ·). Angles are measured from the upward vertical; the base is on the floor, each
    centre of mass at mid-link. q* is the configuration on the submanifold with the end
    effector above the base: (π/3, −2π/3, π/3) for the default height.

    ## Action Space
    ``Box(-torque_limit, torque_limit, (3,), float32)``: the motor torques τ_m [N m]
    (default limit 1000 N m), clipped to the limit and applied in float64.

    ## Observation Space
    ``Box(-inf, inf, (13,), float64)``, named by ``obs_slices``: ``q`` [0:3] link angles
    [rad], ``qdot`` [3:6] [rad/s], ``theta`` [6:9] motor angles [rad], ``theta_dot`` [9:12]
    [rad/s], ``H_d`` [12] the desired energy [J]. With ``obs_noise`` the plant-state parts
    carry Gaussian noise; with ``action_delay`` the motors apply older actions.

    ## Rewards
    r = −w_H ℓ(H̃²) − w_x ℓ(‖x‖²) − w_u ‖u‖² (:mod:`lc_envs.reward`), with H̃ = H − H_d of the
    true state; ``info`` holds each term, the task's terms (H, H_d, H̃, x, ẋ, v) and the
    tick's effort (:mod:`lc_envs.base_env`).

    ## Starting State
    ``initial_state="paper"`` (like Fig. 4): the links at q0 = q* + (0.05, −0.10, 0.15) rad,
    off the submanifold, at rest and held there by the springs (θ0 = q0 + K⁻¹g(q0)).
    ``"equilibrium"``: at rest at (q*, η_d). ``"random"``: a point of the submanifold 0.1 to
    0.3 rad (uniform, either direction) along Zᵀ from q*, plus Gaussian noise of std
    ``reset_noise_scale`` on q, q̇ and θ − (q + K⁻¹g(q)). ``reset(options=...)`` also takes
    explicit state parts (``{"q": ..., "theta": ...}``).

    ## Episode End
    Termination: never (a limit cycle has no goal state). Truncation: after
    ``episode_seconds`` (default 20 s, 20,000 steps; ``info["truncation_reason"] ==
    "time_limit"``), or when the simulation diverges (a non-finite state, a joint speed
    above ``max_joint_velocity``; the reason in ``info``).

    ## Arguments
    The keywords of :class:`ElasticArmConfig` and :class:`~lc_envs.config.MjcfConfig`, and
    ``render_mode``, ``width``, ``height``, ``camera_name`` (``"side"``, ``"track"`` or None).

    ## Version History
    - v0: initial version.
    """

    config_class = ElasticArmConfig
    plant_options = (*LimitCycleEnv.plant_options, "link_mass", "link_inertia", "stiffness", "motor_inertia",
                     "stiffness_scale", "motor_inertia_scale", "link_viscous_friction", "link_coulomb_friction")
    default_camera_config: ClassVar[dict] = {"distance": 2.8, "elevation": -5.0, "azimuth": 90.0,
                                             "lookat": np.array([0.0, 0.0, 0.6])}

    @property
    def obs_slices(self) -> dict[str, slice]:
        n = len(self.link_joints)
        return {"q": slice(0, n), "qdot": slice(n, 2 * n), "theta": slice(2 * n, 3 * n),
                "theta_dot": slice(3 * n, 4 * n), "H_d": slice(4 * n, 4 * n + 1)}

    def _link_joints(self, model: mujoco.MjModel) -> tuple[str, ...]:
        # the plant's convention: each motor drives a rotor hinge, tied to its link hinge by a
        # fixed tendon θ − q (the spring); the link joints are the hinges no motor drives
        driven = {int(model.actuator_trnid[a, 0]) for a in range(model.nu)}
        springs = {}
        for t in range(model.ntendon):
            adr, num = model.tendon_adr[t], model.tendon_num[t]
            joints = [int(model.wrap_objid[k]) for k in range(adr, adr + num)]
            rotors = [j for j in joints if j in driven]
            links = [j for j in joints if j not in driven]
            if num == 2 and len(rotors) == 1 and len(links) == 1:
                springs[links[0]] = (rotors[0], t)
        links = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE and j not in driven]
        missing = [model.joint(j).name for j in links if j not in springs]
        if missing:
            raise ValueError(f"{type(self).__name__}: link joint(s) {missing} have no spring tendon to a motor-driven rotor")
        #: the rotor joint and the spring tendon of each link joint, in order
        self.rotor_joints = tuple(model.joint(springs[j][0]).name for j in links)
        self._spring_tendons = tuple(springs[j][1] for j in links)
        return tuple(model.joint(j).name for j in links)

    # --- plant ------------------------------------------------------------------------------

    def _apply_plant_overrides(self, model: mujoco.MjModel) -> None:
        cfg = self.config
        for i, (link, rotor) in enumerate(zip(self.link_joints, self.rotor_joints, strict=True)):
            body = model.jnt_bodyid[model.joint(link).id]
            if getattr(cfg, "link_mass", None) is not None:
                model.body_mass[body] = cfg.link_mass[i]
            if getattr(cfg, "link_inertia", None) is not None:
                model.body_inertia[body] = cfg.link_inertia[i]
            if cfg.motor_inertia is not None:
                model.body_inertia[model.jnt_bodyid[model.joint(rotor).id]] = cfg.motor_inertia[i]
            if cfg.stiffness is not None:
                model.tendon_stiffness[self._spring_tendons[i]] = cfg.stiffness[i]
            model.tendon_stiffness[self._spring_tendons[i]] *= cfg.stiffness_scale[i]
            model.body_inertia[model.jnt_bodyid[model.joint(rotor).id]] *= cfg.motor_inertia_scale[i]
        dofs = [model.joint(j).dofadr[0] for j in self.link_joints]
        if cfg.link_viscous_friction is not None:
            model.dof_damping[dofs] = cfg.link_viscous_friction
        if cfg.link_coulomb_friction is not None:
            model.dof_frictionloss[dofs] = cfg.link_coulomb_friction
        self.rotor_qpos = np.array([model.joint(j).qposadr[0] for j in self.rotor_joints])
        self.rotor_dofs = np.array([model.joint(j).dofadr[0] for j in self.rotor_joints])
        #: K [N m/rad] and B [kg m^2] of the plant, diagonal entries (a rotor's inertia about
        #: its hinge axis)
        self.stiffness = model.tendon_stiffness[list(self._spring_tendons)].copy()
        self.motor_inertia = np.array([_axial_inertia(model, model.joint(j).id) for j in self.rotor_joints])

    def physical_energy(self) -> float:
        q, qdot = self.link_state()
        theta, theta_dot = self.data.qpos[self.rotor_qpos], self.data.qvel[self.rotor_dofs]
        spring = theta - q
        return (self.dynamics.kinetic_energy(q, qdot) + self.dynamics.potential_energy(q)
                + 0.5 * float(theta_dot @ (self.motor_inertia * theta_dot)) + 0.5 * float(spring @ (self.stiffness * spring)))

    def _motor_dofs(self) -> np.ndarray:
        return self.rotor_dofs

    def _state_address(self, key: str) -> tuple[np.ndarray, bool]:
        return {"q": (self.link_qpos, False), "qdot": (self.link_dofs, True),
                "theta": (self.rotor_qpos, False), "theta_dot": (self.rotor_dofs, True)}[key]

    # --- task -------------------------------------------------------------------------------

    def _build_task(self) -> LimitCycleTask:
        cfg = self.config
        model = self.dynamics
        constraint = EndEffectorHeightOrientation(model.frame_id("ee"), cfg.constraint_height,
                                                  cfg.constraint_orientation)
        q_star = self._equilibrium_above_base(constraint)
        if cfg.q_star is not None:
            x = constraint.value(model, cfg.q_star)
            if np.linalg.norm(x) > 1e-6:
                raise ValueError(f"q_star must lie on the submanifold x(q) = 0, but x(q_star) = {x.tolist()}")
            q_star = project_to_submanifold(constraint, model, cfg.q_star)
        if cfg.eta_d is not None:
            potential = ElasticPotential(model, self.stiffness, cfg.eta_d)
            q_star = ConstrainedMinimizer(model, constraint).solve(potential, q_star)
            eta_d = cfg.eta_d
        else:
            eta_d = self.held_motor_position(q_star)
        return LimitCycleTask(model, constraint, self._spring_potential(q_star, eta_d), q_star, cfg.schedule)

    def _spring_potential(self, q_star: np.ndarray, eta_d: np.ndarray) -> ElasticPotential:
        """U(η_d, ·), checked to have a minimum at q* (Paper E assumption (5)); η_d becomes
        the plant's set point."""
        potential = ElasticPotential(self.dynamics, self.stiffness, eta_d)
        if np.linalg.eigvalsh(potential.hessian(q_star)).min() <= 0.0:
            raise ValueError(
                f"q*={q_star.tolist()} is not a minimum of U(eta_d, q): the springs do not hold the arm there "
                "(Paper E assumption (5)); choose a stiffer spring or another q_star"
            )
        #: η_d [rad], the motor-side set point of Paper E
        self.eta_d = eta_d
        return potential

    def _equilibrium_above_base(self, constraint: EndEffectorHeightOrientation) -> np.ndarray:
        model = self.dynamics
        frame = constraint.frame

        def residual(q):
            return np.append(constraint.value(model, q), model.frame_pose(q, frame)[0][0])

        sol = scipy.optimize.root(residual, np.array([np.pi / 3, -2 * np.pi / 3, np.pi / 3]), tol=1e-13)
        if not sol.success or np.linalg.norm(residual(sol.x)) > 1e-9:
            raise ValueError(
                f"no configuration puts the end effector at height {constraint.height} m with orientation "
                f"{constraint.orientation} rad above the base; give q_star explicitly"
            )
        return sol.x

    # --- initial states ---------------------------------------------------------------------

    def held_motor_position(self, q: np.ndarray) -> np.ndarray:
        """θ that holds the links at rest at q: K(θ − q) = g(q)."""
        return q + self.dynamics.gravity(q) / self.stiffness

    def _paper_start(self) -> np.ndarray:
        """The links' angles of the ``"paper"`` start [rad] (held at rest by the springs)."""
        return self.task.q_bar + PAPER_START_OFFSET

    def _initial_state(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        qpos, qvel = np.zeros(self.model.nq), np.zeros(self.model.nv)
        q_star = self.task.q_bar
        if name == "paper":
            q = self._paper_start()
            theta = self.held_motor_position(q)
        elif name == "equilibrium":
            q, theta = q_star.copy(), self.eta_d.copy()
        else:
            rng, sigma = self.np_random, self.config.reset_noise_scale
            _, jac = self.task.constraint.value_jacobian(self.dynamics, q_star)
            z = np.linalg.svd(jac)[2][-1]
            s = rng.choice([-1.0, 1.0]) * rng.uniform(*RANDOM_START_ALONG)
            q = project_to_submanifold(self.task.constraint, self.dynamics, q_star + s * z)
            n = len(q)
            q = q + sigma * rng.standard_normal(n)
            theta = self.held_motor_position(q) + sigma * rng.standard_normal(n)
            qvel[self.link_dofs] = sigma * rng.standard_normal(n)
        qpos[self.link_qpos], qpos[self.rotor_qpos] = q, theta
        return qpos, qvel


def _axial_inertia(model: mujoco.MjModel, joint: int) -> float:
    """The inertia [kg m^2] of a hinge's body about the hinge axis (through the body's centre
    of mass, where the rotors have theirs)."""
    body = model.jnt_bodyid[joint]
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.body_iquat[body])
    rot = rot.reshape(3, 3)
    axis = model.jnt_axis[joint]
    return float(axis.dot(rot @ np.diag(model.body_inertia[body]) @ rot.T @ axis))
