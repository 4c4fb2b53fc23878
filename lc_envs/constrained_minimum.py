"""The constrained minimum of a potential on the submanifold, Paper E (10) and F (12).

    q̄ = argmin_q U(q)  s.t.  x(q) = 0

is the configuration with x(q̄) = 0 and n(q̄) = Z(q̄) ∇U(q̄) = 0, the first-order
condition projected on the nullspace (E(11), F(13)). For Paper E's q̄_x(η) it is needed at
every control tick, so it is solved by Newton's method on F(q) = [x(q); n(q)] warm-started
from the previous solution, with the exact Jacobian

    ∂F/∂q = [J; Z ∇²U − μᵀ J̇(q, q̇ = Zᵀ)],   μ = (J Jᵀ)⁻¹ J ∇U,

and a backtracking line search on ‖F‖. Between control ticks the solution moves
continuously with the potential's parameter, so a call first tries chord steps with the
inverse Jacobian of the previous solve (two residual evaluations when the warm start is
good) and falls back to the full Newton iteration when they do not converge fast. If that
fails too (a far-off warm start), the solver walks the potential's parameter (η for
Paper E) from a reference value to the requested one in steps, solving each step from the
last. A solution must be a minimum along the submanifold, d n/ds > 0 in the direction Zᵀ,
checked with every exact Jacobian; saddles and maxima are rejected.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from lc_envs.constraints import Constraint
from lc_envs.dynamics import RigidBodyModel
from lc_envs.linalg import small_inverse
from lc_envs.nullspace import nullspace_base

__all__ = ["ConstrainedMinimizer", "ConstrainedMinimumError"]

#: a chord step must shrink ‖F‖ at least by this factor, or the exact Jacobian is used
_CHORD_CONTRACTION = 0.25
_CHORD_STEPS = 3


class ConstrainedMinimumError(RuntimeError):
    """Newton's method and the continuation fallback both failed."""


class ConstrainedMinimizer:
    """Solves x(q) = 0, Z(q)∇U(q) = 0 for a potential with ``value``/``gradient``/``hessian``.

    Args:
        model: rigid-body model (for the constraint's kinematics).
        constraint: the constraint x(q).
        tol: residual tolerance on ‖[x; n]‖ (units of x and N m).
        max_iter: Newton iterations per attempt.
    """

    def __init__(self, model: RigidBodyModel, constraint: Constraint, tol: float = 1e-10, max_iter: int = 30):
        self.model = model
        self.constraint = constraint
        self.tol = tol
        self.max_iter = max_iter
        #: residual evaluations of the last call (for benchmarks)
        self.last_evaluations = 0
        self._jacobian_inverse: np.ndarray | None = None

    def forget(self) -> None:
        """Drop the Jacobian kept from the last solve (the next call starts with exact Newton)."""
        self._jacobian_inverse = None

    def residual(self, potential, q: np.ndarray) -> np.ndarray:
        """F(q) = [x(q); n(q)]."""
        return self._residual(potential, q)[0]

    def _residual(self, potential, q: np.ndarray):
        self.last_evaluations += 1
        x, jac = self.constraint.value_jacobian(self.model, q)
        z, _ = nullspace_base(jac)
        grad = potential.gradient(q)
        f = np.concatenate((x, (z.dot(grad),)))
        return f, math.sqrt(f.dot(f)), jac, z, grad

    def _jacobian(self, potential, q: np.ndarray, jac: np.ndarray, z: np.ndarray, grad: np.ndarray) -> np.ndarray:
        dn = z.dot(potential.hessian(q))
        if not self.constraint.constant_jacobian:
            # ∇U = Jᵀμ + Zᵀ n with μ = (J Jᵀ)⁻¹ J ∇U; since J Zᵀ = 0 and Z·∂Z = 0 (‖Z‖ = 1),
            # ∇Uᵀ ∂Zᵀ/∂q_j = −μᵀ (∂J/∂q_j) Zᵀ = −[μᵀ J̇(q, q̇ = Zᵀ)]_j (symmetry of second
            # derivatives): one J̇ evaluation instead of n
            mu = small_inverse(jac.dot(jac.T)).dot(jac.dot(grad))
            dn = dn - mu.dot(self.constraint.evaluate(self.model, q, z)[2])
        return np.vstack([jac, dn])

    def newton(self, potential, q0: np.ndarray) -> np.ndarray | None:
        """Chord steps, then damped Newton from q0; the minimum, or None if no minimum was reached."""
        self.last_evaluations = 0
        q = np.array(q0, dtype=float)
        f, fnorm, jac, z, grad = self._residual(potential, q)
        if self._jacobian_inverse is not None:
            for _ in range(_CHORD_STEPS):
                if fnorm <= self.tol:
                    return q
                q_new = q - self._jacobian_inverse.dot(f)
                f_new, fnorm_new, jac_new, z_new, grad_new = self._residual(potential, q_new)
                if fnorm_new > _CHORD_CONTRACTION * fnorm:
                    break
                q, f, fnorm, jac, z, grad = q_new, f_new, fnorm_new, jac_new, z_new, grad_new
        for _ in range(self.max_iter):
            df = self._jacobian(potential, q, jac, z, grad)
            if df[-1].dot(z) <= 0.0:  # second-order condition: U curves upwards along the submanifold
                return None
            try:
                df_inv = small_inverse(df)
            except np.linalg.LinAlgError:
                return None
            self._jacobian_inverse = df_inv
            if fnorm <= self.tol:
                return q
            step = -df_inv.dot(f)
            t = 1.0
            while True:
                q_new = q + t * step
                f_new, fnorm_new, jac_new, z_new, grad_new = self._residual(potential, q_new)
                if fnorm_new < (1.0 - 1e-4 * t) * fnorm or t < 1e-6:
                    break
                t *= 0.5
            if t < 1e-6:
                return None
            q, f, fnorm, jac, z, grad = q_new, f_new, fnorm_new, jac_new, z_new, grad_new
            if fnorm <= self.tol and t == 1.0:
                return q
        return None

    def solve(
        self,
        potential,
        q0: np.ndarray,
        continuation: tuple[Callable[[float], None], np.ndarray] | None = None,
        steps: int = 16,
    ) -> np.ndarray:
        """The constrained minimum, warm-started at q0.

        Args:
            potential: object with ``value``, ``gradient``, ``hessian``.
            q0: warm start [rad].
            continuation: optional fallback ``(set_parameter, q_ref)``: ``set_parameter(s)``
                moves the potential's parameter to the fraction s ∈ [0, 1] of the way from
                its reference value (s = 0, whose minimum is ``q_ref``) to the requested one
                (s = 1, left set on return).
            steps: continuation steps.
        """
        q = self.newton(potential, q0)
        if q is not None:
            return q
        if continuation is not None:
            set_parameter, q_ref = continuation
            q = np.array(q_ref, dtype=float)
            self.forget()
            for s in np.linspace(0.0, 1.0, steps + 1)[1:]:
                set_parameter(float(s))
                q = self.newton(potential, q)
                if q is None:
                    break
            set_parameter(1.0)
            if q is not None:
                return q
        self.forget()
        raise ConstrainedMinimumError(
            f"no constrained minimum found from q0={np.asarray(q0).tolist()} (tolerance {self.tol})"
        )
