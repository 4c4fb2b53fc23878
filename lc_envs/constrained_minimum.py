"""The constrained minimum of a potential on the submanifold, Paper E (10) and F (12).

    q̄ = argmin_q U(q)  s.t.  x(q) = 0

is the configuration with x(q̄) = 0 and n(q̄) = Z(q̄) ∇U(q̄) = 0, the first-order
condition projected on the nullspace (E(11), F(13)). For Paper E's q̄_x(η) it is needed at
every control tick, so it is solved by Newton's method on F(q) = [x(q); n(q)] warm-started
from the previous solution, with the exact Jacobian

    ∂F/∂q = [J; Z ∇²U − μᵀ J̇(q, q̇ = Zᵀ)],   μ = (J Jᵀ)⁻¹ J ∇U,

and a backtracking line search on ‖F‖. If that fails (a far-off warm start), the solver
falls back to continuation from a reference solution: it walks the potential's parameter
(η for Paper E) from the reference value to the requested one in steps, solving each step
from the last. A solution must also be a minimum along the submanifold, d n/ds > 0 in the
direction Zᵀ; saddles and maxima are rejected.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lc_envs.constraints import Constraint
from lc_envs.dynamics import RigidBodyModel
from lc_envs.nullspace import nullspace_base

__all__ = ["ConstrainedMinimizer", "ConstrainedMinimumError"]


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
        self._eye = np.eye(model.nq)
        #: Newton iterations used by the last call (for benchmarks)
        self.last_iterations = 0

    def residual(self, potential, q: np.ndarray) -> np.ndarray:
        """F(q) = [x(q); n(q)]."""
        x, jac = self.constraint.value_jacobian(self.model, q)
        z, _ = nullspace_base(jac)
        return np.append(x, z @ potential.gradient(q))

    def _residual_jacobian(self, potential, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x, jac = self.constraint.value_jacobian(self.model, q)
        grad = potential.gradient(q)
        z, _ = nullspace_base(jac)
        dn = z @ potential.hessian(q)
        if not self.constraint.constant_jacobian:
            # ∇U = Jᵀμ + Zᵀ n with μ = (J Jᵀ)⁻¹ J ∇U; since J Zᵀ = 0 and Z·∂Z = 0 (‖Z‖ = 1),
            # ∇Uᵀ ∂Zᵀ/∂q_j = −μᵀ (∂J/∂q_j) Zᵀ = −[μᵀ J̇(q, q̇ = Zᵀ)]_j (symmetry of second
            # derivatives): one J̇ evaluation instead of n
            mu = np.linalg.solve(jac @ jac.T, jac @ grad)
            dn -= mu @ self.constraint.evaluate(self.model, q, z)[2]
        f = np.append(x, z @ grad)
        return f, np.vstack([jac, dn]), z

    def newton(self, potential, q0: np.ndarray) -> np.ndarray | None:
        """Damped Newton from q0; the minimum, or None if it did not converge to one."""
        q = np.array(q0, dtype=float)
        f, df, z = self._residual_jacobian(potential, q)
        fnorm = np.linalg.norm(f)
        for it in range(self.max_iter):
            if fnorm <= self.tol:
                self.last_iterations = it
                # second-order condition: U curves upwards along the submanifold (dn/ds > 0)
                return q if df[-1] @ z > 0.0 else None
            try:
                step = np.linalg.solve(df, -f)
            except np.linalg.LinAlgError:
                return None
            t = 1.0
            while True:
                q_new = q + t * step
                f_new = self.residual(potential, q_new)
                fnorm_new = np.linalg.norm(f_new)
                if fnorm_new < (1.0 - 1e-4 * t) * fnorm or t < 1e-6:
                    break
                t *= 0.5
            if t < 1e-6:
                return None
            q, f, fnorm = q_new, f_new, fnorm_new
            if fnorm > self.tol:  # another iteration: it needs the Jacobian there
                f, df, z = self._residual_jacobian(potential, q)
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
            for s in np.linspace(0.0, 1.0, steps + 1)[1:]:
                set_parameter(float(s))
                q = self.newton(potential, q)
                if q is None:
                    break
            set_parameter(1.0)
            if q is not None:
                return q
        raise ConstrainedMinimumError(
            f"no constrained minimum found from q0={np.asarray(q0).tolist()} (tolerance {self.tol})"
        )
