"""A fully actuated arm with joint friction, Paper F's experiment (``lc_envs/FrictionArm-v0``).

Plant (MuJoCo, ``assets/friction_arm.xml`` by default, TORO-inspired, 6 DoF): M q̈ + C q̇ + g = τ + τ_f
with viscous and Coulomb joint friction τ_f = −f_v q̇ − f_c sgn(q̇), i.e. F(26) with
τ_f = Y π, Y = [diag(q̇), diag(sgn q̇)], π = −[f_v; f_c] ≤ 0.

The class takes any serial chain of hinge joints with one motor each (``xml_file``): its link
joints are the MJCF's hinge joints in order, and the task couples one of them to the first
(``coupled_joint``). The environment is documented in the form of Gymnasium's MuJoCo v5
environments in :class:`FrictionArmEnv`.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import mujoco
import numpy as np

from lc_envs.base_env import LimitCycleEnv
from lc_envs.config import MjcfConfig
from lc_envs.constraints import Constraint, JointCoupling, project_to_submanifold
from lc_envs.dynamics import RigidBodyModel
from lc_envs.nullspace import nullspace_base
from lc_envs.potentials import QuadraticPotential
from lc_envs.tasks import LimitCycleTask
from lc_envs.validation import as_integer, as_scalar, as_vector

__all__ = ["FrictionArmConfig", "FrictionArmEnv", "paper_start"]

DEFAULT_Q_D = (0.0, -0.15, 0.0, -1.3, 0.0, 0.0)
ELBOW = 3  # index of q4, the joint coupled to q1 on the shipped arm
PAPER_START_ALONG = 0.1  # rad along the submanifold
PAPER_START_OFF = 0.05  # rad in every constraint coordinate
RANDOM_START_ALONG = (0.08, 0.15)  # rad along the submanifold, either direction


@dataclasses.dataclass
class FrictionArmConfig(MjcfConfig):
    """Keyword arguments of FrictionArmEnv (on top of :class:`~lc_envs.config.MjcfConfig`);
    n is the number of link joints of the MJCF file.

    Attributes:
        mass_scale: factor on every link mass and inertia of the plant (one or n, > 0).
        viscous_friction: f_v [N m s/rad], one or n values >= 0 (None: the MJCF file's damping).
        coulomb_friction: f_c [N m], one or n values >= 0 (None: the MJCF file's frictionloss).
        q_d: desired configuration [rad], n values in [−π, π].
        coupled_joint: index of the joint coupled to the first one (1 to n − 1).
        coupling: the factor c of q_c − q_d,c = c (q1 − q_d,1) [rad/rad].
        k_n: stiffness of the virtual potential [N m/rad].
    """

    xml_file: str = "friction_arm.xml"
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
    coupled_joint: int = ELBOW
    coupling: float = 5.0
    k_n: float = 40.0

    def validate(self) -> None:
        super().validate()
        self.coupling = as_scalar(self.coupling, "coupling")
        self.k_n = as_scalar(self.k_n, "k_n", low=0.0, low_inclusive=False)

    def validate_dims(self, n: int) -> None:
        if n < 2:
            raise ValueError(f"xml_file: FrictionArmEnv needs a chain of at least 2 hinge joints, {self.xml_file} has {n}")
        self.mass_scale = as_vector(self.mass_scale, n, "mass_scale", low=0.0, low_inclusive=False)
        for name in ("viscous_friction", "coulomb_friction"):
            value = getattr(self, name)
            if value is not None:
                setattr(self, name, as_vector(value, n, name, low=0.0))
        self.q_d = as_vector(self.q_d, n, "q_d", low=-np.pi, high=np.pi)
        self.coupled_joint = as_integer(self.coupled_joint, "coupled_joint", low=1, high=n - 1)


class FrictionArmEnv(LimitCycleEnv):
    """Paper F's friction-compensation task on a fully actuated arm.

    ## Description
    A serial chain of n hinge joints with a motor each and viscous and Coulomb joint friction
    (default: the TORO-inspired 6-DoF arm, f_v = 0.25 N m s/rad and f_c = 0.25 N m on every
    joint, a level at which the uncompensated controller with K_H = 5 s/rad² cannot sustain
    the oscillation at H_d = 0.2 J while the adaptive one can: docs/paper-f.md). The task
    (Paper F Sec. IV) is the constraint F(27): every joint held at q_d except the first and
    the ``coupled_joint``, which follows it, q_c − q_d,c = c (q1 − q_d,1) with c = ``coupling``
    (on the shipped arm: the shoulder pitch q1 and the elbow q4, c = 5, a handshake-like
    oscillation). The energy is F(14) with U = ½ k_n ‖q − q_d‖². The default
    q_d = (0, −0.15, 0, −1.3, 0, 0) rad has the upper arm hanging slightly abducted and the
    forearm pointing forward (q_d,1 = 0 as in the paper).

    ## Action Space
    ``Box(-torque_limit, torque_limit, (n,), float32)``: the joint torques τ [N m] (default
    limit 100 N m), clipped to the limit and applied in float64.

    ## Observation Space
    ``Box(-inf, inf, (2n + 1,), float64)``, named by ``obs_slices``: ``q`` [0:n] joint
    angles [rad], ``qdot`` [n:2n] [rad/s], ``H_d`` [2n] the desired energy [J] (13 entries on
    the shipped arm). With ``obs_noise`` the angles and speeds carry Gaussian noise; with
    ``action_delay`` the motors apply older actions.

    ## Rewards
    r = −w_H ℓ(H̃²) − w_x ℓ(‖x‖²) − w_u ‖u‖² (:mod:`lc_envs.reward`), with H̃ = H − H_d of the
    true state; ``info`` holds each term, the task's terms (H, H_d, H̃, x, ẋ, v) and the
    tick's effort (:mod:`lc_envs.base_env`).

    ## Starting State
    ``initial_state="paper"``: displaced along the submanifold by 0.1 rad (½ k_n s0² = 0.2 J
    at the default k_n) and off it by 0.05 rad in every constraint coordinate (the smallest
    joint offset that does it, orthogonal to Z), at rest. ``"equilibrium"``: at rest at q_d.
    ``"random"``: 0.08 to 0.15 rad (uniform, either direction) along the submanifold, so that
    the arm starts with ½ k_n s² ≥ 0.13 J and is not held by stiction, plus Gaussian noise of
    std ``reset_noise_scale`` on q and q̇. ``reset(options=...)`` also takes explicit state
    parts (``{"q": ..., "qdot": ...}``).

    ## Episode End
    Termination: never (a limit cycle has no goal state). Truncation: after
    ``episode_seconds`` (default 30 s, 30,000 steps; ``info["truncation_reason"] ==
    "time_limit"``), or when the simulation diverges (a non-finite state, a joint speed
    above ``max_joint_velocity``; the reason in ``info``).

    ## Arguments
    The keywords of :class:`FrictionArmConfig` and :class:`~lc_envs.config.MjcfConfig`, and
    ``render_mode``, ``width``, ``height``, ``camera_name`` (``"side"``, ``"track"`` or None;
    an MJCF file without a ``"side"`` camera renders from the free camera by default).

    ## Version History
    - v0: initial version.
    """

    config_class = FrictionArmConfig
    plant_options = (*LimitCycleEnv.plant_options, "mass_scale", "viscous_friction", "coulomb_friction")
    default_camera_config: ClassVar[dict] = {"distance": 2.2, "elevation": -10.0, "azimuth": 125.0,
                                             "lookat": np.array([0.1, -0.2, 1.0])}
    @property
    def obs_slices(self) -> dict[str, slice]:
        n = len(self.link_joints)
        return {"q": slice(0, n), "qdot": slice(n, 2 * n), "H_d": slice(2 * n, 2 * n + 1)}

    def _link_joints(self, model: mujoco.MjModel) -> tuple[str, ...]:
        return tuple(model.joint(j).name for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE)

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
        constraint = JointCoupling(cfg.q_d, cfg.coupled_joint, cfg.coupling)
        return LimitCycleTask(self.dynamics, constraint, QuadraticPotential(cfg.k_n, cfg.q_d), cfg.q_d,
                              cfg.schedule)

    def _initial_state(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        qpos, qvel = np.zeros(self.model.nq), np.zeros(self.model.nv)
        constraint, q_bar = self.task.constraint, self.task.q_bar
        if name == "paper":
            q = paper_start(constraint, self.dynamics, q_bar)
        elif name == "equilibrium":
            q = q_bar.copy()
        else:
            rng, sigma = self.np_random, self.config.reset_noise_scale
            along = rng.choice([-1.0, 1.0]) * rng.uniform(*RANDOM_START_ALONG)
            z, _ = nullspace_base(constraint.value_jacobian(self.dynamics, q_bar)[1])
            q = q_bar + along * z
            if not constraint.constant_jacobian:
                q = project_to_submanifold(constraint, self.dynamics, q)
            n = len(q_bar)
            q = q + sigma * rng.standard_normal(n)
            qvel[self.link_dofs] = sigma * rng.standard_normal(n)
        qpos[self.link_qpos] = q
        return qpos, qvel


def paper_start(constraint: Constraint, model: RigidBodyModel, q_bar: np.ndarray) -> np.ndarray:
    """Paper F's start [rad]: PAPER_START_ALONG along the submanifold from q̄ (unit nullspace
    base) and PAPER_START_OFF in every constraint coordinate (the smallest joint offset that
    does it; exact for joint constraints, to first order for frame terms)."""
    _, jac = constraint.value_jacobian(model, q_bar)
    z, _ = nullspace_base(jac)
    off = np.linalg.lstsq(jac, np.full(constraint.dim, PAPER_START_OFF), rcond=None)[0]
    return q_bar + PAPER_START_ALONG * z + off
