"""Constraint functions x(q) : Rⁿ → Rⁿ⁻¹ whose zero set is the 1-D submanifold of a task.

A constraint returns x, its Jacobian J = ∂x/∂q and J̇ = dJ/dt along q̇. The two papers'
choices are here:

- :class:`EndEffectorHeightOrientation`, Paper E Sec. V: x1 = z_ee − z_d (m),
  x2 = ψ − ψ_d (rad), ψ the end-effector orientation in the vertical plane.
- :class:`JointCoupling`, Paper F (27): x_i = q_i − q_d,i − q_c,i for every joint but the
  first, with the elbow coupled to the first joint, q_c = c (q_1 − q_d,1).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from lc_envs.dynamics import RigidBodyModel

__all__ = ["Constraint", "EndEffectorHeightOrientation", "JointCoupling", "project_to_submanifold"]


class Constraint(ABC):
    """x(q) with a full-rank (n−1) x n Jacobian near the submanifold x = 0."""

    #: number of constraint coordinates, n − 1
    dim: int
    #: True when J does not depend on q (then J̇ = 0 and the nullspace base is constant)
    constant_jacobian: bool = False

    @abstractmethod
    def value_jacobian(self, model: RigidBodyModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x(q), J(q))."""

    @abstractmethod
    def evaluate(self, model: RigidBodyModel, q: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x(q), J(q), J̇(q, q̇)); J̇ q̇ is the velocity-product part of ẍ."""

    def value(self, model: RigidBodyModel, q: np.ndarray) -> np.ndarray:
        """x(q)."""
        return self.value_jacobian(model, q)[0]


class EndEffectorHeightOrientation(Constraint):
    """Paper E's task: end effector at height ``height`` and at angle ``orientation``.

    For a chain moving in the vertical x-z plane with hinge axes along y, ψ is the rotation
    of the end-effector frame about +y (ψ = q1 + q2 + q3 for the ElasticArm), so ψ = 0
    keeps the last link vertical and the end-effector plate parallel to the floor.

    Args:
        frame: Pinocchio frame index of the end effector (an MJCF site).
        height: desired height z_d of the frame origin above the floor [m].
        orientation: desired orientation ψ_d [rad].
    """

    dim = 2

    def __init__(self, frame: int, height: float, orientation: float = 0.0):
        self.frame = frame
        self.height = float(height)
        self.orientation = float(orientation)

    def _x(self, pose: np.ndarray) -> np.ndarray:
        rows = pose.tolist()
        z, psi = rows[2][3], math.atan2(rows[0][2], rows[2][2])
        # wrap the orientation error to (−π, π] so that the constraint is smooth near its zero
        dpsi = (psi - self.orientation + math.pi) % (2.0 * math.pi) - math.pi
        return np.array((z - self.height, dpsi))

    def value_jacobian(self, model, q):
        pose, jac = model.frame_jacobian(q, self.frame)
        return self._x(pose), jac[2::2]  # rows z and ω_y

    def evaluate(self, model, q, qdot):
        pose, jac, jac_dot = model.frame_kinematics(q, qdot, self.frame)
        return self._x(pose), jac[2::2], jac_dot[2::2]  # rows z and ω_y


class JointCoupling(Constraint):
    """Paper F (27): every joint but the first held at q_d, one joint coupled to the first.

    x_i = q_i − q_d,i − c·(q_1 − q_d,1)·[i = coupled], i = 2..n. The paper writes
    q_c = 5 q_1 and chooses q_d,1 = 0; measuring the coupling from q_d,1 gives the same
    constraint there and keeps x(q_d) = 0 for any q_d,1.

    Args:
        q_d: desired configuration (n,) [rad], the minimum of the virtual potential.
        coupled_joint: 0-based index of the joint coupled to the first (the elbow).
        coupling: the factor c [rad/rad].
    """

    constant_jacobian = True

    def __init__(self, q_d: np.ndarray, coupled_joint: int, coupling: float):
        n = len(q_d)
        if not 1 <= coupled_joint < n:
            raise ValueError(f"coupled_joint must be in [1, {n - 1}], got {coupled_joint}")
        self.q_d = np.array(q_d, dtype=float)
        self.coupled_joint = coupled_joint
        self.coupling = float(coupling)
        self.dim = n - 1
        a = np.eye(n)[1:]
        a[coupled_joint - 1, 0] = -self.coupling
        self.A = a
        self._jac_dot = np.zeros_like(a)

    def value(self, model, q):
        return self.A.dot(q - self.q_d)

    def value_jacobian(self, model, q):
        return self.value(model, q), self.A

    def evaluate(self, model, q, qdot):
        return self.value(model, q), self.A, self._jac_dot


def project_to_submanifold(constraint: Constraint, model: RigidBodyModel, q: np.ndarray,
                           tol: float = 1e-12, max_iter: int = 50) -> np.ndarray:
    """The nearest-ish point of x(q) = 0: Gauss-Newton steps q ← q − J⁺ x(q).

    Raises:
        ValueError: if the iteration does not reach ‖x‖ ≤ tol.
    """
    q = np.array(q, dtype=float)
    for _ in range(max_iter):
        x, jac = constraint.value_jacobian(model, q)
        if np.linalg.norm(x) <= tol:
            return q
        q = q - np.linalg.lstsq(jac, x, rcond=None)[0]
    raise ValueError(f"could not bring q={q.tolist()} onto the submanifold (‖x‖ = {np.linalg.norm(x):.3g})")
