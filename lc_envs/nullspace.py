"""The nullspace decomposition of both papers (E Sec. III-B, F Sec. II-A).

For a constraint x(q) with full-rank Jacobian J ((n−1) x n) the joint velocity splits as

    q̇ = J^{+M} ẋ + Zᵀ v,        [ẋ; v] = J_N q̇,   J_N = [J; N],

with Z (1 x n) a nullspace base (J Zᵀ = 0), N = Λn⁻¹ Z M the dynamically consistent
nullspace projector (J M⁻¹ Nᵀ = 0), J^{+M} = M⁻¹ Jᵀ Λx, Λx = (J M⁻¹ Jᵀ)⁻¹ and
Λn = Z M Zᵀ. In these coordinates M q̈ + C q̇ + g = τ reads

    Λ [ẍ; v̇] + Γ [ẋ; v] = J_N⁻ᵀ (τ − g),   Λ = diag(Λx, Λn),

    Γx  = Λx (J M⁻¹ C − J̇) J^{+M},   Γxn = Λx (J M⁻¹ C − J̇) Zᵀ,
    Γnx = −Γxnᵀ,                     Γn  = Λn (N M⁻¹ C − Ṅ) Zᵀ,

and Λ̇ = Γ + Γᵀ (passivity is preserved).

Choice of Z: the generalized cross product of the rows of J (the vector of signed maximal
minors), scaled to unit Euclidean norm. It is smooth wherever J has full rank and never
flips sign, and with ‖Z‖ = 1 the nullspace velocity v is the joint-space speed along the
submanifold in rad/s, which is what gives the papers' K_H (s/rad²) and α their meaning.
"""

from __future__ import annotations

import numpy as np

from lc_envs.constraints import Constraint
from lc_envs.dynamics import RigidBodyModel

__all__ = ["NullspaceTerms", "NullspaceDecomposition", "nullspace_base"]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # np.cross costs ~20x more than this for one pair of 3-vectors
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def nullspace_base(jac: np.ndarray, jac_dot: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """Unit nullspace base Z of a full-rank (n−1) x n Jacobian, and Ż from J̇.

    Z_i = (−1)^i det(J without column i) / norm; Ż follows from Jacobi's rule for the
    derivative of a determinant (one row of the minor replaced by its derivative at a time).
    For n = 3 this is the cross product of the two rows of J.
    """
    n = jac.shape[1]
    if n == 3:
        z = _cross(jac[0], jac[1])
    else:
        minors = np.moveaxis(jac[:, _MINOR_COLUMNS[n]], 1, 0)  # (n, n-1, n-1): minor i drops column i
        z = _SIGNS[n] * np.linalg.det(minors)
    norm = np.sqrt(z @ z)
    if norm < 1e-12:
        raise np.linalg.LinAlgError("constraint Jacobian is rank deficient: no 1-D nullspace")
    z_unit = z / norm
    if jac_dot is None:
        return z_unit, None
    if n == 3:
        z_dot = _cross(jac_dot[0], jac[1]) + _cross(jac[0], jac_dot[1])
    else:
        minors_dot = np.moveaxis(jac_dot[:, _MINOR_COLUMNS[n]], 1, 0)
        m = n - 1
        replaced = np.repeat(minors[:, None], m, axis=1)  # (n, m, m, m): copy r has row r replaced
        rows = np.arange(m)
        replaced[:, rows, rows, :] = minors_dot[:, rows, :]
        z_dot = _SIGNS[n] * np.linalg.det(replaced).sum(axis=1)
    z_unit_dot = (z_dot - z_unit * (z_unit @ z_dot)) / norm
    return z_unit, z_unit_dot


def _inverse(a: np.ndarray) -> np.ndarray:
    """Matrix inverse; closed form for 2 x 2 (np.linalg.inv costs ~10 µs per call)."""
    if a.shape == (2, 2):
        (p, q), (r, s) = a
        det = p * s - q * r
        return np.array([[s, -q], [-r, p]]) / det
    return np.linalg.inv(a)


class _ByDimension(dict):
    def __init__(self, build):
        super().__init__()
        self._build = build

    def __missing__(self, n):
        self[n] = value = self._build(n)
        return value


_MINOR_COLUMNS = _ByDimension(lambda n: np.array([[j for j in range(n) if j != i] for i in range(n)]))
_SIGNS = _ByDimension(lambda n: (-1.0) ** np.arange(n))


class NullspaceDecomposition:
    """The terms of the decomposition at one state (q, q̇).

    Always present: q, qdot, M, M_inv, x, J, J_dot, Z, N, J_pinv (J^{+M}), Lambda_x, Lambda_n,
    xdot, v. With ``gamma``: C and Gamma_xn; Z_dot, N_dot, Gamma_x and Gamma_n are computed
    on first access (each controller needs a different subset of them).
    """

    __slots__ = ("q", "qdot", "M", "M_inv", "x", "J", "J_dot", "Z", "N", "J_pinv", "Lambda_x", "Lambda_n",
                 "xdot", "v", "C", "Gamma_xn", "_a", "_z_dot", "_n_dot", "_gamma_x", "_gamma_n")

    def __init__(self, **terms):
        for name in self.__slots__:
            setattr(self, name, terms.get(name))

    @property
    def Z_dot(self) -> np.ndarray:
        """Ż (n,) along q̇."""
        if self._z_dot is None:
            self._z_dot = nullspace_base(self.J, self.J_dot)[1]
        return self._z_dot

    @property
    def N_dot(self) -> np.ndarray:
        """Ṅ (n,) = d/dt (Λn⁻¹ Z M), with Ṁ = C + Cᵀ."""
        if self._n_dot is None:
            z, z_dot, m, mz, lam = self.Z, self.Z_dot, self.M, self.M @ self.Z, self.Lambda_n
            m_dot = self.C + self.C.T
            lam_dot = 2.0 * (z_dot @ mz) + z @ m_dot @ z
            self._n_dot = (m @ z_dot + m_dot @ z) / lam - self.N * (lam_dot / lam)
        return self._n_dot

    @property
    def Gamma_x(self) -> np.ndarray:
        """Γx = Λx (J M⁻¹ C − J̇) J^{+M}."""
        if self._gamma_x is None:
            self._gamma_x = self._a @ self.J_pinv
        return self._gamma_x

    @property
    def Gamma_n(self) -> float:
        """Γn = Λn (N M⁻¹ C − Ṅ) Zᵀ = (Z C − Λn Ṅ) Zᵀ."""
        if self._gamma_n is None:
            self._gamma_n = float((self.Z @ self.C - self.Lambda_n * self.N_dot) @ self.Z)
        return self._gamma_n

    @property
    def J_N(self) -> np.ndarray:
        """Extended Jacobian [J; N] (n x n)."""
        return np.vstack([self.J, self.N])

    @property
    def J_N_inv(self) -> np.ndarray:
        """[J^{+M} Zᵀ], the inverse of J_N."""
        return np.column_stack([self.J_pinv, self.Z])

    @property
    def Gamma(self) -> np.ndarray:
        """Full n x n Γ with Γnx = −Γxnᵀ."""
        top = np.column_stack([self.Gamma_x, self.Gamma_xn])
        bottom = np.append(-self.Gamma_xn, self.Gamma_n)
        return np.vstack([top, bottom])

    @property
    def Lambda(self) -> np.ndarray:
        """Block-diagonal n x n Λ = diag(Λx, Λn)."""
        n = len(self.q)
        out = np.zeros((n, n))
        out[:-1, :-1] = self.Lambda_x
        out[-1, -1] = self.Lambda_n
        return out

    def kinetic_energy_split(self) -> tuple[float, float]:
        """(½ ẋᵀ Λx ẋ, ½ Λn v²) [J]; they sum to ½ q̇ᵀ M q̇."""
        return 0.5 * float(self.xdot @ self.Lambda_x @ self.xdot), 0.5 * self.Lambda_n * self.v**2


class NullspaceTerms:
    """Evaluates the decomposition of a constraint on a model, one state at a time.

    Args:
        model: the (controller's) rigid-body model.
        constraint: the constraint x(q).
    """

    def __init__(self, model: RigidBodyModel, constraint: Constraint):
        self.model = model
        self.constraint = constraint
        self._z_constant: np.ndarray | None = None
        if constraint.constant_jacobian:
            _, jac = constraint.value_jacobian(model, np.zeros(model.nq))
            self._z_constant, _ = nullspace_base(jac)
            self._z_dot_zero = np.zeros(model.nq)

    def _mass_and_base(self, q: np.ndarray):
        m = self.model.mass_matrix(q)
        x, jac = self.constraint.value_jacobian(self.model, q)
        z = self._z_constant if self._z_constant is not None else nullspace_base(jac)[0]
        return m, x, jac, z, m @ z

    def velocities(self, q: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """(M, x, ẋ, v) only: what the task's energy and the environment's ``info`` need."""
        m, x, jac, z, mz = self._mass_and_base(q)
        return m, x, jac @ qdot, float(mz @ qdot) / float(z @ mz)

    def projector(self, q: np.ndarray) -> np.ndarray:
        """N(q) = Λn⁻¹ Z M, the dynamically consistent nullspace projector (n,)."""
        _, _, _, z, mz = self._mass_and_base(q)
        return mz / float(z @ mz)

    def evaluate(self, q: np.ndarray, qdot: np.ndarray, gamma: bool = True) -> NullspaceDecomposition:
        """Decompose at (q, q̇); with ``gamma`` also C and the Γ blocks (some on first access)."""
        model = self.model
        m = model.mass_matrix(q)
        m_inv = model.mass_matrix_inverse(q)
        x, jac, jac_dot = self.constraint.evaluate(model, q, qdot)
        z = self._z_constant if self._z_constant is not None else nullspace_base(jac)[0]
        mz = m @ z
        lambda_n = float(z @ mz)
        n_row = mz / lambda_n
        j_minv = jac @ m_inv
        lambda_x = _inverse(j_minv @ jac.T)
        j_pinv = j_minv.T @ lambda_x
        terms = dict(q=q, qdot=qdot, M=m, M_inv=m_inv, x=x, J=jac, J_dot=jac_dot, Z=z, N=n_row, J_pinv=j_pinv,
                     Lambda_x=lambda_x, Lambda_n=lambda_n, xdot=jac @ qdot, v=float(n_row @ qdot))
        if self._z_constant is not None:
            terms["_z_dot"] = self._z_dot_zero
        if gamma:
            c = model.coriolis_matrix(q, qdot)
            a = lambda_x @ (j_minv @ c - jac_dot)
            terms.update(C=c, _a=a, Gamma_xn=a @ z)
        return NullspaceDecomposition(**terms)
