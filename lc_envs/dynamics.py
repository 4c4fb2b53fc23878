"""Rigid-body dynamics of the link side, from Pinocchio, built from the plant's description.

The controllers never read MuJoCo's internals: they see the robot through this model, which
Pinocchio parses from the same MJCF file as the plant (:meth:`RigidBodyModel.from_mjcf`), or
from which the plant was generated (a URDF robot, :mod:`lc_envs.robots`). The inertial
parameters are then copied from the compiled MuJoCo model: the plant's own model (for its
``info`` and the metrics) carries the plant options, while a controller's comes from the
plant's description, which has none (:attr:`lc_envs.base_env.LimitCycleEnv.nominal`), and
can be perturbed further (:meth:`RigidBodyModel.perturbed`) to evaluate model mismatch.

Conventions: joint-space quantities in SI units (rad, rad/s, N m); frame Jacobians are
6 x n, linear part first, expressed in the world frame at the frame origin
(Pinocchio's ``LOCAL_WORLD_ALIGNED``).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import mujoco
import numpy as np
import pinocchio as pin

from lc_envs.validation import as_vector

__all__ = ["RigidBodyModel"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class RigidBodyModel:
    """M(q), C(q, q̇), g(q), frame kinematics and ABA derivatives of a serial chain.

    Args:
        model: the Pinocchio model of the chain, one revolute joint per link joint, named as
            the plant's joints (copied, not changed).
        mj_model: the compiled MuJoCo plant (possibly with overridden parameters); its
            gravity and its link masses, centres of mass and inertias are copied into the
            Pinocchio model, by joint name. None keeps the Pinocchio model's own (a plant
            still to be generated from it).
    """

    def __init__(self, model: pin.Model, mj_model: mujoco.MjModel | None):
        self.model = model.copy()
        self.joint_names = list(self.model.names[1:])
        self.nq = self.model.nq
        if mj_model is not None:
            self._copy_inertias(mj_model)
        self.data = self.model.createData()
        # Pinocchio 3 fills only the upper triangle of M and M⁻¹, Pinocchio 4 both: check once
        probe = pin.crba(self.model, self.data, np.linspace(0.1, 0.7, self.model.nq)).copy()
        self._upper_only = not np.allclose(probe, probe.T)

    def _copy_inertias(self, mj_model: mujoco.MjModel) -> None:
        self.model.gravity.linear = np.array(mj_model.opt.gravity, dtype=float)
        for jid, name in enumerate(self.joint_names, start=1):
            mj_joint = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
            body = mj_model.jnt_bodyid[mj_joint]
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, mj_model.body_iquat[body])
            rot = rot.reshape(3, 3)
            inertia_com = rot @ np.diag(mj_model.body_inertia[body]) @ rot.T
            self.model.inertias[jid] = pin.Inertia(
                float(mj_model.body_mass[body]), np.array(mj_model.body_ipos[body]), inertia_com
            )

    @classmethod
    def from_mjcf(cls, mjcf_path: str, mj_model: mujoco.MjModel) -> RigidBodyModel:
        """The model of an MJCF file whose first body under ``worldbody`` is the chain."""
        return cls(pin.buildModelFromMJCF(mjcf_path), mj_model)

    def _full(self, m: np.ndarray) -> np.ndarray:
        # Pinocchio returns a fresh array; only version 3 needs the lower triangle filled in
        return np.triu(m) + np.triu(m, 1).T if self._upper_only else m

    # --- model variants -------------------------------------------------------------------

    def perturbed(self, mass_scale: float | Sequence[float] = 1.0) -> RigidBodyModel:
        """A copy whose link masses (and, with them, rotational inertias) are scaled.

        Scaling the mass and the inertia about the centre of mass by the same factor is a
        uniform change of density: the centres of mass stay where they are.

        Args:
            mass_scale: one factor for all links or one per link (> 0).
        """
        scale = as_vector(mass_scale, self.nq, "mass_scale", low=0.0, low_inclusive=False)
        other = copy.copy(self)
        other.model = self.model.copy()
        for jid in range(1, self.model.njoints):
            inertia = self.model.inertias[jid]
            s = float(scale[jid - 1])
            other.model.inertias[jid] = pin.Inertia(inertia.mass * s, inertia.lever.copy(), inertia.inertia * s)
        other.data = other.model.createData()
        return other

    def __getstate__(self) -> dict:
        # Pinocchio's Data is scratch memory of the model's algorithms and does not survive a
        # copy whole (its regressor buffers): a copy makes its own
        state = self.__dict__.copy()
        del state["data"]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.data = self.model.createData()

    @property
    def link_masses(self) -> np.ndarray:
        """Mass of each link [kg]."""
        return np.array([self.model.inertias[j].mass for j in range(1, self.model.njoints)])

    def frame_id(self, name: str) -> int:
        """Pinocchio frame index of an MJCF body, site or joint name."""
        if not self.model.existFrame(name):
            raise ValueError(f"unknown frame {name!r}; frames: {[f.name for f in self.model.frames]}")
        return self.model.getFrameId(name)

    # --- dynamics -------------------------------------------------------------------------

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia matrix M(q) [kg m^2], symmetric."""
        return self._full(pin.crba(self.model, self.data, q))

    def mass_matrix_inverse(self, q: np.ndarray) -> np.ndarray:
        """M(q)⁻¹ [1/(kg m^2)], symmetric."""
        return self._full(pin.computeMinverse(self.model, self.data, q))

    def coriolis_matrix(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Coriolis matrix C(q, q̇) with Ṁ = C + Cᵀ [kg m^2/s]."""
        return pin.computeCoriolisMatrix(self.model, self.data, q, qdot)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity torque g(q) = ∇U_g(q) [N m]."""
        return pin.computeGeneralizedGravity(self.model, self.data, q)

    def gravity_jacobian(self, q: np.ndarray) -> np.ndarray:
        """∂g/∂q = ∇²U_g(q) [N m/rad]."""
        return pin.computeGeneralizedGravityDerivatives(self.model, self.data, q)

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential U_g(q) [J], zero when every centre of mass is at z = 0."""
        return float(pin.computePotentialEnergy(self.model, self.data, q))

    def kinetic_energy(self, q: np.ndarray, qdot: np.ndarray) -> float:
        """½ q̇ᵀ M(q) q̇ [J]."""
        return float(pin.computeKineticEnergy(self.model, self.data, q, qdot))

    def forward_dynamics(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ = M⁻¹(τ − C q̇ − g) [rad/s^2] (articulated-body algorithm)."""
        return pin.aba(self.model, self.data, q, qdot, tau)

    def forward_dynamics_derivatives(
        self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q̈, ∂q̈/∂q, ∂q̈/∂q̇, M⁻¹) of the forward dynamics at (q, q̇, τ), from one pass.

        The arrays are the model's scratch data: valid until its next call.
        """
        pin.computeABADerivatives(self.model, self.data, q, qdot, tau)
        data = self.data
        return data.ddq, data.ddq_dq, data.ddq_dv, self._full(data.Minv)

    # --- kinematics -----------------------------------------------------------------------

    def frame_pose(self, q: np.ndarray, frame: int) -> tuple[np.ndarray, np.ndarray]:
        """World position [m] and rotation matrix of a frame."""
        pin.forwardKinematics(self.model, self.data, q)
        placement = pin.updateFramePlacement(self.model, self.data, frame)
        return placement.translation.copy(), placement.rotation.copy()

    def frame_jacobian(self, q: np.ndarray, frame: int) -> tuple[np.ndarray, np.ndarray]:
        """Homogeneous transform (4 x 4, world frame) and 6 x n LOCAL_WORLD_ALIGNED Jacobian of a frame."""
        pin.computeJointJacobians(self.model, self.data, q)
        pose = pin.updateFramePlacement(self.model, self.data, frame).np
        return pose, pin.getFrameJacobian(self.model, self.data, frame, _LWA)

    def frame_kinematics(self, q: np.ndarray, qdot: np.ndarray, frame: int
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Homogeneous transform, 6 x n Jacobian and its time derivative of a frame.

        Jacobians are LOCAL_WORLD_ALIGNED: [linear velocity of the frame origin; angular
        velocity], both in world coordinates.
        """
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, qdot)
        pose = pin.updateFramePlacement(self.model, self.data, frame).np
        jac = pin.getFrameJacobian(self.model, self.data, frame, _LWA)
        return pose, jac, pin.getFrameJacobianTimeVariation(self.model, self.data, frame, _LWA)
