"""The spring-torque loop of both elastic designs, continuous and sampled.

Both Paper E designs make the spring torque τ_s = K(θ − q) track a desired torque τ_des
with the motors: the cascaded design (``baselines.cascaded``) with τ_des from the rigid
law, ``elastic-lc`` (``baselines.elastic``) with τ_des = K(η − q) + τ_d, for which E(12b) is
exactly the law below with full feedforward (its first three terms are B η̈ by (12a), and
τ̈_des + K q̈ = K η̈ + τ̈_d). With B θ̈ = τ_m − τ_s (E(3b)) the spring torque obeys

    τ̈_s = a (τ_m − τ_s) − K q̈,        a = K B⁻¹ (per joint),

and the continuous law

    τ_m = τ_s + a⁻¹ (τ̈_des + K q̈ + d − K_τ e − D_τ ė),        e = τ_s − τ_des,

gives the error dynamics ë + D_τ ė + K_τ e = d (E(15b) with d = 0). The feedforward
variants of the cascade are choices of d: ``full`` d = 0; ``first`` (τ̇_des in the damping
only) d = −(τ̈_des + K q̈); ``none`` (a PD on the torque error) d = −(τ̈_des + K q̈ + D_τ τ̇_des).

Sampled realizations, τ_m held over the control period Δt:

- ``zoh``: the continuous law evaluated at the sample and held. Its error follows E(15b)
  only as Δt → 0: the held torque lags, which for ``elastic-lc`` shows as an energy offset
  first order in Δt (docs/paper-e.md).
- ``exact``: over the period, with q̈(t) ≈ q̈ + q⃛ t (the model's jerk), the state
  X = (τ_s, τ̇_s) of each joint is a linear oscillator of frequency ω = √a driven by
  u(t) = τ_m − B q̈(t); its sampled map is exact in closed form,

      X_{k+1} = A X_k + b (τ_m − B q̈) − r B q⃛,
      A = [[c, s/ω], [−ω s, c]],  b = (1 − c, ω s),  r = (Δt − s/ω, 1 − c),
      c = cos ωΔt,  s = sin ωΔt.

  The error E = X − R with R = (τ_des, τ̇_des) is given the poles of the continuous loop,
  exp(λΔt) for λ² + D_τ λ + K_τ = 0 (state feedback −L E, Ackermann), and the feedforward
  makes the rest of the period's motion what the continuous loop would do: the forced
  response Γ d of ë + D_τ ė + K_τ e = d with d held, and the reference's own motion
  R_{k+1} − A R_k, R_{k+1} from τ_des, τ̇_des, τ̈_des by second-order Taylor expansion (least
  squares on b, the one direction a held input can move). By Cayley–Hamilton the sampled
  torque error then satisfies the recurrence of E(15b)'s sampled solutions,
  e_{k+2} − tr(Φ) e_{k+1} + det(Φ) e_k = 0, Φ = exp([[0, 1], [−K_τ, −D_τ]] Δt), up to the
  error of the second-order prediction over one period; for any gains, also where a
  zero-order hold is unstable (K_τ = 1e8 at 1 ms).

Either way the torque is a per-joint linear combination of τ_s, τ̇_s, τ_des, τ̇_des, τ̈_des,
q̈, q⃛ and d, whose coefficients the loop computes once: :meth:`SpringTorqueLoop.command` is
eight products and a sum.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

__all__ = ["DISCRETIZATIONS", "SpringTorqueLoop", "exact_torque_loop"]

DISCRETIZATIONS = ("exact", "zoh")


def exact_torque_loop(a: float, dt: float, k_tau: float, d_tau: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, b, r, L, Γ) of one joint's exactly discretized torque loop.

    A, b, r: X_{k+1} = A X_k + b u_0 + r u_1 for X = (τ_s, τ̇_s), τ̈_s = a (u(t) − τ_s) and the
    input u(t) = u_0 + u_1 t over dt; L: state feedback u_0 = −L E placing eig(A − b L) at
    exp(λ_{1,2} dt), λ² + D_τ λ + K_τ = 0; Γ: forced response of the target loop
    ë + D_τ ė + K_τ e = d to d held over dt.
    """
    omega = np.sqrt(a)
    c, s = np.cos(omega * dt), np.sin(omega * dt)
    a_mat = np.array([[c, s / omega], [-omega * s, c]])
    b = np.array([1.0 - c, omega * s])
    r = np.array([dt - s / omega, 1.0 - c])
    target = np.array([[0.0, 1.0], [-k_tau, -d_tau]])
    phi = scipy.linalg.expm(target * dt)
    gamma = np.linalg.solve(target, (phi - np.eye(2)) @ np.array([0.0, 1.0]))
    ctrb = np.column_stack([b, a_mat @ b])
    char = a_mat @ a_mat - np.trace(phi) * a_mat + np.linalg.det(phi) * np.eye(2)
    gain = np.array([0.0, 1.0]) @ np.linalg.solve(ctrb, char)
    return a_mat, b, r, gain, gamma


class SpringTorqueLoop:
    """Motor torques that make τ_s = K(θ − q) track τ_des, continuous law sampled by
    ``discretization`` (module docstring).

    Args:
        stiffness: K [N m/rad] per joint.
        motor_inertia: B [kg m²] per joint.
        K_tau: [1/s²] per joint; D_tau: [1/s] per joint.
        dt: control period [s].
        discretization: ``"exact"`` or ``"zoh"``.
    """

    #: the signals :meth:`command` combines, in the order of :attr:`coefficients`
    SIGNALS = ("tau_s", "tau_s_dot", "tau_des", "tau_des_dot", "tau_des_ddot", "tau_des_dddot", "qddot", "qdddot",
               "d")

    def __init__(self, stiffness: np.ndarray, motor_inertia: np.ndarray, K_tau: np.ndarray, D_tau: np.ndarray,
                 dt: float, discretization: str):
        if discretization not in DISCRETIZATIONS:
            raise ValueError(f"discretization must be one of {', '.join(map(repr, DISCRETIZATIONS))}, "
                             f"got {discretization!r}")
        self.discretization = discretization
        k, b_m = np.asarray(stiffness, dtype=float), np.asarray(motor_inertia, dtype=float)
        k_tau, d_tau = np.asarray(K_tau, dtype=float), np.asarray(D_tau, dtype=float)
        zero = np.zeros_like(k)
        if discretization == "zoh":
            inv_a = b_m / k
            coefficients = (1.0 - inv_a * k_tau, -inv_a * d_tau, inv_a * k_tau, inv_a * d_tau, inv_a, zero, b_m, zero,
                            inv_a)
        else:
            #: (A, b, r, L, Γ) per joint (exact_torque_loop)
            self.loops = [exact_torque_loop(ki / bi, dt, kt, dti)
                          for ki, bi, kt, dti in zip(k, b_m, k_tau, d_tau, strict=True)]
            a_mat, b, r, gain, gamma = (np.array(x) for x in zip(*self.loops, strict=True))
            beta = b / np.einsum("ij,ij->i", b, b)[:, None]  # least squares on b: u_0 = β·(wanted) − L E
            c_ref = beta[:, 0] - np.einsum("ij,ijk->ik", beta, a_mat)[:, 0]
            c_vel = beta[:, 0] * dt + beta[:, 1] - np.einsum("ij,ijk->ik", beta, a_mat)[:, 1]
            c_acc = beta[:, 0] * 0.5 * dt * dt + beta[:, 1] * dt
            c_jerk = beta[:, 0] * dt**3 / 6.0 + beta[:, 1] * 0.5 * dt * dt
            coefficients = (-gain[:, 0], -gain[:, 1], c_ref + gain[:, 0], c_vel + gain[:, 1], c_acc, c_jerk, b_m,
                            b_m * np.einsum("ij,ij->i", beta, r), np.einsum("ij,ij->i", beta, gamma))
        #: (8, n): τ_m = Σ_j coefficients[j] ⊙ signal_j
        self.coefficients = np.array(coefficients)

    def command(self, tau_s: np.ndarray, tau_s_dot: np.ndarray, tau_des: np.ndarray, tau_des_dot: np.ndarray,
                tau_des_ddot: np.ndarray, tau_des_dddot: np.ndarray | float, qddot: np.ndarray, qdddot: np.ndarray,
                d: np.ndarray | float = 0.0) -> np.ndarray:
        """The motor torques τ_m [N m] for this sample (signals per joint, see ``SIGNALS``)."""
        c = self.coefficients
        return (c[0] * tau_s + c[1] * tau_s_dot + c[2] * tau_des + c[3] * tau_des_dot + c[4] * tau_des_ddot
                + c[5] * tau_des_dddot + c[6] * qddot + c[7] * qdddot + c[8] * d)
