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

Evaluation without M⁻¹. With J⁺ = Jᵀ(JJᵀ)⁻¹ (a right inverse with Z J⁺ = 0, constant when
J is), [J; Z]⁻¹ = [J⁺, Zᵀ], and the block inverse of [J; Z] M⁻¹ [J; Z]ᵀ gives

    Λx = J⁺ᵀ M J⁺ − b bᵀ / Λn,   b = J⁺ᵀ M Zᵀ,        J^{+M} = J⁺ − Zᵀ (N J⁺),

and, since Jᵀ J^{+M}ᵀ + Nᵀ Z = I and J^{+M} ẋ = q̇ − Zᵀ v, every torque of the form
τ₀ + J_Nᵀ ([[0, Γxn], [−Γxnᵀ, 0]] [ẋ; v] + [f_x + Γx ẋ_r; f_n]) is

    τ₀ + Jᵀ (f_x − Λx J̇ q̇_r) + (I − Nᵀ Z) C q̇_r + Nᵀ (f_n − Cz·(q̇ − Zᵀv) + J̇z·Λx ẋ),
    q̇_r = J^{+M} ẋ_r + Zᵀ v,   Cz = C Zᵀ,   J̇z = J̇ Zᵀ

(:meth:`NullspaceDecomposition.task_torque`): no inverse of M, no Γ matrix. The Γ blocks
themselves are computed on first access, for the users that need them (the reference
orbit needs Γn; the tests check every block against the general transformation).
"""

from __future__ import annotations

import math

import numpy as np

from lc_envs.constraints import Constraint
from lc_envs.dynamics import RigidBodyModel
from lc_envs.linalg import small_inverse

__all__ = ["NullspaceDecomposition", "NullspaceTerms", "nullspace_base"]


def _unit_cross(jac: np.ndarray) -> tuple[np.ndarray, float]:
    """Unit cross product of the two rows of a 2 x 3 Jacobian and the cross product's norm
    (np.cross costs ~20x more)."""
    (a0, a1, a2), (b0, b1, b2) = jac.tolist()
    z0, z1, z2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
    norm = math.sqrt(z0 * z0 + z1 * z1 + z2 * z2)
    if norm < 1e-12:
        raise np.linalg.LinAlgError("constraint Jacobian is rank deficient: no 1-D nullspace")
    return np.array((z0 / norm, z1 / norm, z2 / norm)), norm


def nullspace_base(jac: np.ndarray, jac_dot: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """Unit nullspace base Z of a full-rank (n−1) x n Jacobian, and Ż from J̇.

    Z_i = (−1)^i det(J without column i) / norm; Ż follows from Jacobi's rule for the
    derivative of a determinant (one row of the minor replaced by its derivative at a time).
    For n = 3 this is the cross product of the two rows of J.
    """
    n = jac.shape[1]
    if n == 3 and jac_dot is None:
        return _unit_cross(jac)[0], None
    if n == 3:
        z = np.array([jac[0, 1] * jac[1, 2] - jac[0, 2] * jac[1, 1], jac[0, 2] * jac[1, 0] - jac[0, 0] * jac[1, 2],
                      jac[0, 0] * jac[1, 1] - jac[0, 1] * jac[1, 0]])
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
        z_dot = np.cross(jac_dot[0], jac[1]) + np.cross(jac[0], jac_dot[1])
    else:
        minors_dot = np.moveaxis(jac_dot[:, _MINOR_COLUMNS[n]], 1, 0)
        m = n - 1
        replaced = np.repeat(minors[:, None], m, axis=1)  # (n, m, m, m): copy r has row r replaced
        rows = np.arange(m)
        replaced[:, rows, rows, :] = minors_dot[:, rows, :]
        z_dot = _SIGNS[n] * np.linalg.det(replaced).sum(axis=1)
    z_unit_dot = (z_dot - z_unit * (z_unit @ z_dot)) / norm
    return z_unit, z_unit_dot


def _cross_base(jac: np.ndarray) -> tuple[np.ndarray, float]:
    """(unit Z, norm of the generalized cross product) of a full-rank (n−1) x n Jacobian."""
    if jac.shape[1] == 3:
        return _unit_cross(jac)
    minors = np.moveaxis(jac[:, _MINOR_COLUMNS[jac.shape[1]]], 1, 0)
    z = _SIGNS[jac.shape[1]] * np.linalg.det(minors)
    norm = float(np.sqrt(z @ z))
    return nullspace_base(jac)[0], norm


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

    Always present: q, qdot, M, x, J, J_dot, Z, Z_scale (the norm of the generalized cross
    product Z was scaled from), N, Lambda_n, xdot, v; with ``gamma`` also C, Cz = C Zᵀ and
    J_dot_z = J̇ Zᵀ (None for a constant J, where J̇ = 0). Computed on first access: Lambda_x
    (for a constant J, where it is a rank-one update of a Gram matrix), M_inv, J_pinv (J^{+M}),
    Z_dot, N_dot, Gamma_xn, Gamma_x, Gamma_n and the full matrices.
    """

    __slots__ = ("q", "qdot", "M", "x", "J", "J_dot", "Z", "Z_scale", "N", "Lambda_n", "xdot", "v", "C", "Cz",
                 "J_dot_z", "_lambda_x", "_gram", "_j_plus", "_minv", "_z_dot", "_n_dot", "_j_pinv")

    def __init__(self, q, qdot, M, x, J, J_dot, Z, Z_scale, N, Lambda_n, xdot, v, lambda_x=None, gram=None,
                 j_plus=None, z_dot=None):
        self.q, self.qdot, self.M, self.x, self.J, self.J_dot, self.Z_scale = q, qdot, M, x, J, J_dot, Z_scale
        self.Z, self.N, self.Lambda_n, self.xdot, self.v = Z, N, Lambda_n, xdot, v
        self.C = self.Cz = self.J_dot_z = self._minv = self._n_dot = self._j_pinv = None
        self._lambda_x, self._gram, self._j_plus, self._z_dot = lambda_x, gram, j_plus, z_dot

    @property
    def Lambda_x(self) -> np.ndarray:
        """Λx = (J M⁻¹ Jᵀ)⁻¹ ((n−1) x (n−1)); for a constant J, J⁺ᵀ M J⁺ − b bᵀ / Λn."""
        if self._lambda_x is None:
            gram = self._gram
            b = gram[:-1, -1:]
            self._lambda_x = gram[:-1, :-1] - b * (b.T / self.Lambda_n)
        return self._lambda_x

    def Lambda_x_times(self, y: np.ndarray) -> np.ndarray:
        """Λx y, without forming Λx where it is not formed yet (a constant J)."""
        if self._lambda_x is None:
            gram = self._gram
            b = gram[:-1, -1]
            return gram[:-1, :-1].dot(y) - b * (float(b.dot(y)) / self.Lambda_n)
        return self._lambda_x.dot(y)

    @property
    def J_plus(self) -> np.ndarray:
        """J⁺ = Jᵀ (J Jᵀ)⁻¹, the right inverse with Z J⁺ = 0 (n x (n−1))."""
        if self._j_plus is None:
            self._j_plus = self.J.T.dot(small_inverse(self.J.dot(self.J.T)))
        return self._j_plus

    # --- the torque of both papers' controllers ----------------------------------------------

    def task_torque(self, tau0: np.ndarray, f_x: np.ndarray, f_n: float, xdot_r: np.ndarray | None = None
                    ) -> np.ndarray:
        """τ₀ + J_Nᵀ ([[0, Γxn], [−Γxnᵀ, 0]] [ẋ; v] + [f_x + Γx ẋ_r; f_n]) [N m] (module docstring).

        The Γ-coupling is the power-conserving term of Paper F (25); ``xdot_r`` adds Γx ẋ_r to
        the constraint-space force (the sliding PID of Paper F (18)). Needs ``gamma``.
        """
        v, cz = self.v, self.Cz
        # the terms v Z·Cz of (I − NᵀZ) C q̇_r and of Cz·(q̇ − Zᵀv) cancel
        along = f_n - float(cz.dot(self.qdot))
        moving = self.J_dot_z is not None  # J varies: the J̇ terms (zero for a constant J, left out there)
        if moving:
            along += float(self.J_dot_z.dot(self.Lambda_x_times(self.xdot)))
        if xdot_r is None:  # q̇_r = Zᵀ v
            if moving:
                f_x = f_x - v * self.Lambda_x_times(self.J_dot_z)
            return tau0 + v * cz + self.J.T.dot(f_x) + self.N * along
        jp_xr = self.J_plus.dot(xdot_r)
        qdot_r_x = jp_xr - self.Z * float(self.N.dot(jp_xr))  # J^{+M} ẋ_r; q̇_r = this + Zᵀ v
        c_qr = self.C.dot(qdot_r_x)
        along -= float(self.Z.dot(c_qr))
        if moving:
            f_x = f_x - self.Lambda_x_times(self.J_dot.dot(qdot_r_x) + v * self.J_dot_z)
        return tau0 + c_qr + v * cz + self.J.T.dot(f_x) + self.N * along

    # --- terms computed on first access -------------------------------------------------------

    @property
    def M_inv(self) -> np.ndarray:
        if self._minv is None:
            self._minv = np.linalg.inv(self.M)
        return self._minv

    @property
    def J_pinv(self) -> np.ndarray:
        """J^{+M} = J⁺ − Zᵀ (N J⁺) (n x (n−1))."""
        if self._j_pinv is None:
            j_plus = self.J_plus
            self._j_pinv = j_plus - np.outer(self.Z, self.N.dot(j_plus))
        return self._j_pinv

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
            z, z_dot, m, lam = self.Z, self.Z_dot, self.M, self.Lambda_n
            mz = m @ z
            m_dot = self.C + self.C.T
            lam_dot = 2.0 * (z_dot @ mz) + z @ m_dot @ z
            self._n_dot = (m @ z_dot + m_dot @ z) / lam - self.N * (lam_dot / lam)
        return self._n_dot

    @property
    def Gamma_xn(self) -> np.ndarray:
        """Γxn = Λx (J M⁻¹ C − J̇) Zᵀ = J^{+M}ᵀ C Zᵀ − Λx J̇ Zᵀ."""
        if self.J_dot_z is None:
            return self.J_pinv.T @ self.Cz
        return self.J_pinv.T @ self.Cz - self.Lambda_x @ self.J_dot_z

    @property
    def Gamma_x(self) -> np.ndarray:
        """Γx = Λx (J M⁻¹ C − J̇) J^{+M}."""
        return (self.J_pinv.T @ self.C - self.Lambda_x @ self.J_dot) @ self.J_pinv

    @property
    def Gamma_n(self) -> float:
        """Γn = Λn (N M⁻¹ C − Ṅ) Zᵀ = (Z C − Λn Ṅ) Zᵀ."""
        return float((self.Z @ self.C - self.Lambda_n * self.N_dot) @ self.Z)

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
        self.constant = constraint.constant_jacobian
        self._rows = np.zeros((2, model.nq))
        if self.constant:
            _, jac = constraint.value_jacobian(model, np.zeros(model.nq))
            self._jac = jac
            self._z, self._z_scale = _cross_base(jac)
            self._zero_dot = np.zeros_like(jac)
            self._zero_z_dot = np.zeros(model.nq)
            # [J⁺, Zᵀ] = [J; Z]⁻¹, constant: Λx, Λn and M Zᵀ from one Gram matrix per state
            self._basis = np.linalg.inv(np.vstack([jac, self._z]))
            self._basis_t = self._basis.T.copy()
            self._j_plus = self._basis[:, :-1]
            self._rows[1] = self._z

    def _base(self, q: np.ndarray, qdot: np.ndarray | None):
        """(x, J, J̇, Z, |cross product|): the constraint's kinematics (J̇ only with q̇)."""
        if self.constant:
            return self.constraint.value(self.model, q), self._jac, self._zero_dot, self._z, self._z_scale
        if qdot is None:
            x, jac = self.constraint.value_jacobian(self.model, q)
            jac_dot = None
        else:
            x, jac, jac_dot = self.constraint.evaluate(self.model, q, qdot)
        return (x, jac, jac_dot, *_cross_base(jac))

    def _gram(self, q: np.ndarray, qdot: np.ndarray):
        """(q̇ᵀMq̇, ZMq̇, ZMZᵀ, x, J): the Gram matrix of [q̇; Z] in the metric M, and the kinematics."""
        m = self.model.mass_matrix(q)
        x, jac, _, z, _ = self._base(q, None)
        rows = self._rows
        rows[0] = qdot
        if not self.constant:
            rows[1] = z
        (qmq, zmq), (_, zmz) = rows.dot(m).dot(rows.T).tolist()
        return qmq, zmq, zmz, x, jac

    def velocities(self, q: np.ndarray, qdot: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, float]:
        """(½ q̇ᵀ M q̇ [J], x, ẋ, v) only: what the task's energy and the environment's ``info`` need."""
        qmq, zmq, zmz, x, jac = self._gram(q, qdot)
        return 0.5 * qmq, x, jac.dot(qdot), zmq / zmz

    def kinetic_energy_split(self, q: np.ndarray, qdot: np.ndarray) -> tuple[float, float]:
        """(½ ẋᵀ Λx ẋ, ½ Λn v²) [J]: the kinetic energy in the constraint space and in the nullspace."""
        qmq, zmq, zmz, _, _ = self._gram(q, qdot)
        nullspace = 0.5 * zmq * zmq / zmz  # ½ Λn v², v = ZMq̇ / Λn
        return 0.5 * qmq - nullspace, nullspace

    def projector(self, q: np.ndarray) -> np.ndarray:
        """N(q) = Λn⁻¹ Z M, the dynamically consistent nullspace projector (n,)."""
        m = self.model.mass_matrix(q)
        z = self._base(q, None)[3]
        mz = m.dot(z)
        return mz / float(z.dot(mz))

    def evaluate(self, q: np.ndarray, qdot: np.ndarray, gamma: bool = True) -> NullspaceDecomposition:
        """Decompose at (q, q̇); with ``gamma`` also C, C Zᵀ and J̇ Zᵀ."""
        model = self.model
        m = model.mass_matrix(q)
        x, jac, jac_dot, z, z_scale = self._base(q, qdot)
        if self.constant:
            w = m.dot(self._basis)  # M [J⁺, Zᵀ]
            gram = self._basis_t.dot(w)  # [[J⁺ᵀ M J⁺, b], [bᵀ, Λn]]: Λx = J⁺ᵀ M J⁺ − b bᵀ / Λn
            lambda_n = gram.item(-1)
            lambda_x = None
            mz = w[:, -1]
            j_plus, z_dot = self._j_plus, self._zero_z_dot
        else:
            mz = m.dot(z)
            lambda_n = float(z.dot(mz))
            lambda_x = small_inverse(jac.dot(model.mass_matrix_inverse(q)).dot(jac.T))
            gram = j_plus = z_dot = None
        n_row = mz / lambda_n
        dec = NullspaceDecomposition(q, qdot, m, x, jac, jac_dot, z, z_scale, n_row, lambda_n, jac.dot(qdot),
                                     float(n_row.dot(qdot)), lambda_x, gram, j_plus, z_dot)
        if gamma:
            c = model.coriolis_matrix(q, qdot)
            dec.C, dec.Cz = c, c.dot(z)
            dec.J_dot_z = None if self.constant else jac_dot.dot(z)
        return dec
