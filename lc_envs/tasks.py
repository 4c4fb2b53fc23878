"""A limit-cycle task: the submanifold x(q) = 0, the energy function H on it, and H_d(t).

The energy is the papers' "energy-like" function

    H(q, q̇) = ½ q̇ᵀ M(q) q̇ + U(q) − U(q̄),

with q̄ the constrained minimum of U (so H ≥ 0 on the submanifold, zero only at rest at
q̄). On the limit cycle H = H_d and x = ẋ = 0: the orbit L_d of both papers.

- Paper F (14), (28): U = ½ k_n ‖q − q_d‖², q̄ = q_d.
- Paper E (14) with the controller state at its set point, η = η_d: U = U(η_d, q), the
  gravity and spring potential, q̄ = q̄_x(η_d) = q*. On Paper E's limit cycle η = η_d
  (Theorem 1), so this is E(14) there; it is also the energy the cascaded design regulates.
  It depends on the link state only, so every controller is measured by the same function.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lc_envs.constrained_minimum import ConstrainedMinimizer
from lc_envs.constraints import Constraint
from lc_envs.dynamics import RigidBodyModel
from lc_envs.nullspace import NullspaceTerms
from lc_envs.schedule import EnergySchedule

__all__ = ["LimitCycleTask", "TaskTerms"]


@dataclass(slots=True)
class TaskTerms:
    """The task quantities at one state: energy [J], constraint coordinates, velocities."""

    H: float
    H_d: float
    x: np.ndarray
    xdot: np.ndarray
    v: float

    @property
    def H_tilde(self) -> float:
        return self.H - self.H_d


class LimitCycleTask:
    """The submanifold, the energy function and the schedule of H_d.

    Args:
        model: rigid-body model of the link side (the plant's nominal model).
        constraint: x(q).
        potential: U(q) with ``value``, ``gradient`` and ``hessian``.
        q_min: the constrained minimum q̄ of U (checked: x(q̄) = 0 and n(q̄) = 0).
        schedule: H_d(t).
    """

    def __init__(self, model: RigidBodyModel, constraint: Constraint, potential, q_min: np.ndarray,
                 schedule: EnergySchedule):
        self.model = model
        self.constraint = constraint
        self.potential = potential
        self.q_min = np.array(q_min, dtype=float)
        self.schedule = schedule
        self.nullspace = NullspaceTerms(model, constraint)
        self.U_min = potential.value(self.q_min)
        x = constraint.value(model, self.q_min)
        if np.linalg.norm(x) > 1e-8:
            raise ValueError(f"the potential's minimum q̄={self.q_min.tolist()} is off the submanifold: x={x.tolist()}")

    def on_model(self, model: RigidBodyModel) -> tuple[object, np.ndarray, float]:
        """The potential, its constrained minimum q̄ and U(q̄) as another model sees them.

        A controller with a perturbed model computes its energy with its own gravity (Paper E)
        and its own constrained minimum; for a model-free potential (Paper F) nothing changes.
        """
        if model is self.model:
            return self.potential, self.q_min, self.U_min
        potential = self.potential.for_model(model)
        q_min = ConstrainedMinimizer(model, self.constraint).solve(potential, self.q_min)
        return potential, q_min, potential.value(q_min)

    def potential_energy(self, q: np.ndarray) -> float:
        """U(q) − U(q̄) [J]."""
        return self.potential.value(q) - self.U_min

    def terms(self, q: np.ndarray, qd: np.ndarray, t: float) -> TaskTerms:
        """H, H_d(t), x, ẋ and v at (q, q̇) and time t [s]."""
        m, x, xdot, v = self.nullspace.velocities(q, qd)
        h = 0.5 * float(qd @ m @ qd) + self.potential_energy(q)
        return TaskTerms(H=h, H_d=self.schedule(t), x=x, xdot=xdot, v=v)
