"""Potentials whose minimum on the submanifold x(q) = 0 fixes where the orbit lies.

- :class:`QuadraticPotential`, Paper F (28): U(q) = ½ k_n ‖q − q_d‖², a virtual potential.
- :class:`ElasticPotential`, Paper E: U(η, q) = U_g(q) + ½ (η − q)ᵀ K (η − q), the physical
  potential of gravity and springs with the motor position replaced by the controller
  state η (its rest-length adjustment).

Each gives value [J], gradient ∇_q U [N m] and Hessian ∇²_q U [N m/rad].
"""

from __future__ import annotations

import numpy as np

from lc_envs.dynamics import RigidBodyModel

__all__ = ["QuadraticPotential", "ElasticPotential"]


class QuadraticPotential:
    """U(q) = ½ k_n ‖q − q_d‖².

    Args:
        stiffness: k_n [N m/rad], > 0.
        q_d: the configuration of the minimum [rad].
    """

    def __init__(self, stiffness: float, q_d: np.ndarray):
        self.stiffness = float(stiffness)
        self.q_d = np.array(q_d, dtype=float)
        self._hessian = self.stiffness * np.eye(len(self.q_d))

    def value(self, q: np.ndarray) -> float:
        e = q - self.q_d
        return 0.5 * self.stiffness * float(e.dot(e))

    def gradient(self, q: np.ndarray) -> np.ndarray:
        return self.stiffness * (q - self.q_d)

    def hessian(self, q: np.ndarray) -> np.ndarray:
        return self._hessian

    def for_model(self, model: RigidBodyModel) -> QuadraticPotential:
        """The same potential seen through another model (it depends on none)."""
        return self


class ElasticPotential:
    """U(η, q) = U_g(q) + ½ (η − q)ᵀ K (η − q) for a given rest position η.

    ``eta`` is a plain attribute: the elastic controller moves it every control tick.

    Args:
        model: rigid-body model of the link side (for U_g and g).
        stiffness: joint stiffness diag(K) [N m/rad].
        eta: rest position η [rad].
    """

    def __init__(self, model: RigidBodyModel, stiffness: np.ndarray, eta: np.ndarray):
        self.model = model
        self.stiffness = np.array(stiffness, dtype=float)
        self._k = np.diag(self.stiffness)
        self.eta = np.array(eta, dtype=float)

    def value(self, q: np.ndarray) -> float:
        e = self.eta - q
        return self.model.potential_energy(q) + 0.5 * float(e.dot(self.stiffness * e))

    def gradient(self, q: np.ndarray) -> np.ndarray:
        return self.model.gravity(q) - self.stiffness * (self.eta - q)

    def hessian(self, q: np.ndarray) -> np.ndarray:
        return self.model.gravity_jacobian(q) + self._k

    def for_model(self, model: RigidBodyModel) -> ElasticPotential:
        """The same springs and rest position with another model's gravity."""
        return ElasticPotential(model, self.stiffness, self.eta)
