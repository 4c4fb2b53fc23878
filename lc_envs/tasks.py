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

:func:`energy` is the one place where H is computed: the environments' ``info``, the
controllers (on their own, possibly perturbed, model) and Paper E's E(14) with a moving η
all call it.
"""

from __future__ import annotations

import functools
import hashlib
from typing import Any

import numpy as np

from lc_envs.constrained_minimum import ConstrainedMinimizer
from lc_envs.constraints import Constraint
from lc_envs.dynamics import RigidBodyModel
from lc_envs.nullspace import NullspaceTerms
from lc_envs.orbit import ReferenceOrbit, integrate_reference_orbit, shared_orbit
from lc_envs.schedule import EnergySchedule

__all__ = ["LimitCycleTask", "energy", "kinetic_energy"]


def energy(kinetic: float, potential: float, potential_min: float) -> float:
    """H = T + U(q) − U(q̄) [J], Paper E (14), Paper F (14).

    Args:
        kinetic: the kinetic energy T = ½ q̇ᵀ M q̇ [J] (:func:`kinetic_energy`).
        potential: U(q) [J].
        potential_min: U(q̄) [J], the potential at its constrained minimum.
    """
    return kinetic + potential - potential_min


def kinetic_energy(mass_matrix: np.ndarray, qdot: np.ndarray) -> float:
    """T = ½ q̇ᵀ M q̇ [J]."""
    return 0.5 * float(qdot.dot(mass_matrix.dot(qdot)))


class LimitCycleTask:
    """The submanifold, the energy function and the schedule of H_d.

    Args:
        model: rigid-body model of the link side (the plant's own for the environment's task,
            a controller's for its view of it, :meth:`for_model`).
        constraint: x(q).
        potential: U(q) with ``value``, ``gradient``, ``hessian`` and ``for_model``.
        q_bar: the constrained minimum q̄ of U (checked: x(q̄) = 0).
        schedule: H_d(t).
    """

    def __init__(self, model: RigidBodyModel, constraint: Constraint, potential, q_bar: np.ndarray,
                 schedule: EnergySchedule):
        self.model = model
        self.constraint = constraint
        self.potential = potential
        self.q_bar = np.array(q_bar, dtype=float)
        self.schedule = schedule
        self.nullspace = NullspaceTerms(model, constraint)
        self.U_min = potential.value(self.q_bar)
        self._orbits: dict[float, ReferenceOrbit] = {}
        x = constraint.value(model, self.q_bar)
        if np.linalg.norm(x) > 1e-8:
            raise ValueError(f"the potential's minimum q̄={self.q_bar.tolist()} is off the submanifold: x={x.tolist()}")

    def for_model(self, model: RigidBodyModel) -> LimitCycleTask:
        """The same task as another (e.g. a controller's perturbed) model sees it.

        The potential is re-read through the model (Paper E's gravity potential depends on
        it, Paper F's does not) and its constrained minimum solved again on that model.
        """
        if model is self.model:
            return self
        potential = self.potential.for_model(model)
        q_bar = ConstrainedMinimizer(model, self.constraint).solve(potential, self.q_bar)
        return LimitCycleTask(model, self.constraint, potential, q_bar, self.schedule)

    def potential_energy(self, q: np.ndarray) -> float:
        """U(q) − U(q̄) [J]."""
        return self.potential.value(q) - self.U_min

    def energy(self, q: np.ndarray, qdot: np.ndarray, mass_matrix: np.ndarray) -> float:
        """H(q, q̇) [J] with M(q) given (callers have it from their decomposition)."""
        return energy(kinetic_energy(mass_matrix, qdot), self.potential.value(q), self.U_min)

    def terms(self, q: np.ndarray, qdot: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, float]:
        """(H [J], x, ẋ, v [rad/s]) at (q, q̇), from one evaluation of M and the kinematics."""
        kinetic, x, xdot, v = self.nullspace.velocities(q, qdot)
        return energy(kinetic, self.potential.value(q), self.U_min), x, xdot, v

    def info(self, q: np.ndarray, qdot: np.ndarray, h_d: float) -> dict[str, Any]:
        """The task's terms at (q, q̇) and H_d [J]: ``H``, ``H_d``, ``H_tilde`` = H − H_d [J],
        ``x``, ``xdot`` and ``v`` [rad/s] (what the environments' ``info`` reports of the task)."""
        h, x, xdot, v = self.terms(q, qdot)
        return {"H": h, "H_d": h_d, "H_tilde": h - h_d, "x": x, "xdot": xdot, "v": v}

    def reference_orbit(self, H_d: float) -> ReferenceOrbit:
        """The desired orbit L_d at energy H_d [J] (:mod:`lc_envs.orbit`), integrated once per
        task content (:attr:`fingerprint`) and H_d in a process."""
        key = float(H_d)
        if key not in self._orbits:
            self._orbits[key] = shared_orbit(self.fingerprint, key, lambda: integrate_reference_orbit(self, key))
        return self._orbits[key]

    @functools.cached_property
    def fingerprint(self) -> str:
        """A digest of what the task computes, not of how it was configured: M, C, x, J, U and
        ∇U at q̄ and at fixed probe states around it. Tasks with the same fingerprint have the
        same reference orbits (what is not part of a task, e.g. the plant's friction, the
        controllers or the rewards, does not enter), and a parameter cannot be left out of it."""
        digest = hashlib.sha256(type(self.constraint).__name__.encode() + type(self.potential).__name__.encode())
        n = len(self.q_bar)
        for k in range(4):
            q = self.q_bar + 0.1 * k * np.sin(np.arange(1.0, n + 1.0) * (k + 1))
            qdot = np.cos(np.arange(1.0, n + 1.0) * (k + 2))
            x, jac = self.constraint.value_jacobian(self.model, q)
            for values in (q, self.model.mass_matrix(q), self.model.coriolis_matrix(q, qdot), x, jac,
                           (self.potential.value(q),), self.potential.gradient(q)):
                digest.update(np.ascontiguousarray(values, dtype=float).tobytes())
        return digest.hexdigest()
