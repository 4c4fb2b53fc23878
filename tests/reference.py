"""Straightforward evaluations of the control laws, written from the papers' formulas.

The controllers compute the same laws through identities that avoid M⁻¹ and the Γ
matrices (:mod:`lc_envs.nullspace`), reuse work between evaluations and keep the q̄_x
solver warm. This module does none of that: every term is formed as the papers write it
(J^{+M} = M⁻¹JᵀΛx with an explicit inverse, Γ blocks from their definitions, q̄_x(η) by
SciPy's root finder to 1e-13), so that the tests can check that the fast code computes the
same thing. It is slow on purpose.
"""

from __future__ import annotations

import numpy as np
import scipy.optimize

from lc_envs.nullspace import nullspace_base


def decomposition(model, constraint, q, qdot):
    """The terms of Paper E Sec. III-B / Paper F Sec. II-A at (q, q̇), as a dict."""
    m = model.mass_matrix(q).copy()
    m_inv = np.linalg.inv(m)
    c = model.coriolis_matrix(q, qdot).copy()
    x, jac, jac_dot = (np.array(a, dtype=float) for a in constraint.evaluate(model, q, qdot))
    z, _ = nullspace_base(jac)
    lambda_x = np.linalg.inv(jac @ m_inv @ jac.T)
    lambda_n = z @ m @ z
    n_row = (z @ m) / lambda_n
    j_pinv = m_inv @ jac.T @ lambda_x
    a = lambda_x @ (jac @ m_inv @ c - jac_dot)
    return {"M": m, "C": c, "x": x, "J": jac, "Z": z, "N": n_row, "Lambda_x": lambda_x, "J_pinv": j_pinv,
            "Gamma_x": a @ j_pinv, "Gamma_xn": a @ z, "xdot": jac @ qdot, "v": n_row @ qdot, "g": model.gravity(q).copy()}


def task_space_torque(d, f_x, f_n):
    """g + J_Nᵀ ([[0, Γxn], [−Γxnᵀ, 0]] [ẋ; v] + [f_x; f_n]), Paper F (17)."""
    return d["g"] + d["J"].T @ (f_x + d["Gamma_xn"] * d["v"]) + d["N"] * (f_n - d["Gamma_xn"] @ d["xdot"])


def energy(task, q, qdot, m):
    """H = ½ q̇ᵀ M q̇ + U(q) − U(q̄)."""
    return 0.5 * qdot @ m @ qdot + task.potential.value(q) - task.U_min


def rigid(ctrl, q, qdot, h_d):
    """rigid-lc: τ of Paper F ref. [5]."""
    g, task = ctrl.gains, ctrl.task
    d = decomposition(ctrl.model, task.constraint, q, qdot)
    h = energy(task, q, qdot, d["M"])
    f_x = -g.K_x @ d["x"] - g.D_x @ d["xdot"]
    f_n = -g.K_H * (h - h_d) * d["v"] - d["Z"] @ task.potential.gradient(q)
    return task_space_torque(d, f_x, f_n)


def friction(ctrl, q, qdot, h_d, state):
    """friction-lc, Paper F (15)-(20): (τ, next (s_d, σ, π̂))."""
    g, task, dt = ctrl.gains, ctrl.task, ctrl.dt
    s_d, sigma, pi_hat = state["s_d"], state["sigma"], state["pi_hat"]
    d = decomposition(ctrl.model, task.constraint, q, qdot)
    s_tilde = d["xdot"] + g.D_s * d["x"] - s_d
    s_r = g.Q_s * sigma + s_tilde
    xdot_r = d["xdot"] - s_r
    xddot_r = -g.D_s * d["xdot"] - g.kappa * s_d - g.Q_s * np.sign(s_tilde)
    f_x = d["Lambda_x"] @ xddot_r + d["Gamma_x"] @ xdot_r - g.K_s * s_r
    h_tilde = energy(task, q, qdot, d["M"]) - h_d
    y = np.hstack([np.diag(qdot), np.diag(np.sign(qdot))])  # τ_f = Y π
    f_n = -g.K_H * h_tilde * d["v"] - d["Z"] @ task.potential.gradient(q) - d["Z"] @ y @ pi_hat
    tau = task_space_torque(d, f_x, f_n)
    pi_next = pi_hat + dt * g.P * (y.T @ d["Z"]) * h_tilde * d["v"]
    if g.projection:
        pi_next = np.minimum(pi_next, 0.0)
    return tau, {"s_d": np.exp(-g.kappa * dt) * s_d, "sigma": sigma + dt * np.sign(s_tilde), "pi_hat": pi_next}


def acceleration_and_jerk(model, stiffness, q, qdot, theta, theta_dot):
    """q̈ of E(3a) and q⃛ = ∂q̈/∂q q̇ + ∂q̈/∂q̇ q̈ + M⁻¹ K (θ̇ − q̇)."""
    tau = stiffness * (theta - q)
    qddot = model.forward_dynamics(q, qdot, tau).copy()
    _, dq, dv, m_inv = (a.copy() for a in model.forward_dynamics_derivatives(q, qdot, tau))
    return qddot, dq @ qdot + dv @ qddot + m_inv @ (stiffness * (theta_dot - qdot))


def taylor(f, point, first, second, h):
    """f, ḟ, f̈ by central differences along the second-order Taylor curve."""
    f0 = f(*point)
    fp = f(*(p + h * d1 + 0.5 * h * h * d2 for p, d1, d2 in zip(point, first, second, strict=True)))
    fm = f(*(p - h * d1 + 0.5 * h * h * d2 for p, d1, d2 in zip(point, first, second, strict=True)))
    return f0, (fp - fm) / (2 * h), (fp - 2 * f0 + fm) / (h * h)


def q_bar_x(ctrl, eta, guess):
    """q̄_x(η) of Paper E (10): x(q) = 0, Z(q)∇U(η, q) = 0, to 1e-13."""
    model, constraint, k = ctrl.model, ctrl.task.constraint, ctrl.K

    def residual(q):
        x, jac = constraint.value_jacobian(model, q)
        z, _ = nullspace_base(np.array(jac))
        return np.append(x, z @ (model.gravity(q) - k * (eta - q)))

    sol = scipy.optimize.root(residual, guess, tol=1e-13)
    assert sol.success and np.abs(residual(sol.x)).max() < 1e-11
    return sol.x


def elastic_input_function(ctrl, q, qdot, eta):
    """τ_d of E(13)."""
    g = ctrl.gains
    d = decomposition(ctrl.model, ctrl.task.constraint, q, qdot)
    xd, v = d["xdot"], d["v"]
    top = d["J_pinv"].T @ (d["g"] - ctrl.K * (eta - q)) - g.K_x @ d["x"] - g.D_x @ xd + d["Gamma_xn"] * v \
        - g.alpha * v * v * xd
    bottom = -d["Gamma_xn"] @ xd + g.alpha * v * (xd @ xd)
    return d["J"].T @ top + d["N"] * bottom


def torque_loop(ctrl, theta, theta_dot, q, qdot, tau, tau_dot, tau_ddot, tau_dddot, qddot, qdddot, d):
    """The spring-torque loop: the continuous law held (zoh), or per joint the exact sampled
    map's feedback −L E and feedforward of Γ d, R_{k+1} − A R_k (R_{k+1} to third order) and
    the q̈ ramp (exact)."""
    k, b, dt, g = ctrl.K, ctrl.B, ctrl.dt, ctrl.gains
    e, e_dot = k * (theta - q) - tau, k * (theta_dot - qdot) - tau_dot
    if g.discretization == "zoh":
        return k * (theta - q) + b / k * (tau_ddot + k * qddot + d - g.K_tau * e - g.D_tau * e_dot)
    d = np.broadcast_to(d, q.shape)
    out = np.empty_like(q)
    for i, (a_mat, b_vec, ramp, gain, gamma) in enumerate(ctrl.loop.loops):
        ref = np.array([tau[i], tau_dot[i]])
        ref_next = np.array([tau[i] + dt * tau_dot[i] + dt**2 / 2 * tau_ddot[i] + dt**3 / 6 * tau_dddot[i],
                             tau_dot[i] + dt * tau_ddot[i] + dt**2 / 2 * tau_dddot[i]])
        wanted = gamma * d[i] + ref_next - a_mat @ ref + ramp * b[i] * qdddot[i]
        out[i] = b[i] * qddot[i] + b_vec @ wanted / (b_vec @ b_vec) - gain @ np.array([e[i], e_dot[i]])
    return out


def elastic(ctrl, q, qdot, theta, theta_dot, h_d, state):
    """elastic-lc, Paper E (12)-(14): (τ_m, next (η, η̇, q̄))."""
    g, k, b, dt = ctrl.gains, ctrl.K, ctrl.B, ctrl.dt
    eta, eta_dot = state["eta"], state["eta_dot"]
    q_bar = q_bar_x(ctrl, eta, state["q_bar"])
    potential = type(ctrl.potential)(ctrl.model, k, eta)
    h = 0.5 * qdot @ ctrl.model.mass_matrix(q) @ qdot + potential.value(q) - potential.value(q_bar)
    eta_ddot = (-g.K_H * (h - h_d) * k * (q_bar - q) - g.D_eta @ eta_dot - g.K_eta @ (eta - ctrl.eta_d)) / b
    qddot, qdddot = acceleration_and_jerk(ctrl.model, k, q, qdot, theta, theta_dot)
    tau_d, tau_d_dot, tau_d_ddot = taylor(lambda *a: elastic_input_function(ctrl, *a), (q, qdot, eta),
                                          (qdot, qddot, eta_dot), (qddot, qdddot, eta_ddot), g.fd_step)
    if g.discretization == "zoh":  # E(12b) as the paper writes it (with τ̈_d), held
        tau_tilde = k * (theta - eta) - tau_d
        tau_tilde_dot = k * (theta_dot - eta_dot) - tau_d_dot
        tau_m = k * (theta - q) + b * eta_ddot + b / k * (tau_d_ddot - g.D_tau * tau_tilde_dot - g.K_tau * tau_tilde)
    else:  # the torque loop around τ_des = K(η − q) + τ_d, full feedforward; τ⃛_d from the last tick
        previous = state["_tau_d_ddot_prev"]
        tau_d_dddot = 0.0 * q if np.isnan(previous).any() else (tau_d_ddot - previous) / dt
        tau_m = torque_loop(ctrl, theta, theta_dot, q, qdot, k * (eta - q) + tau_d, k * (eta_dot - qdot) + tau_d_dot,
                            k * (eta_ddot - qddot) + tau_d_ddot, tau_d_dddot - k * qdddot, qddot, qdddot, 0.0)
    return tau_m, {"eta": eta + dt * eta_dot + 0.5 * dt * dt * eta_ddot, "eta_dot": eta_dot + dt * eta_ddot,
                   "q_bar": q_bar}


def cascaded(ctrl, q, qdot, theta, theta_dot, h_d, state):
    """cascaded: the rigid law's τ_des tracked by the torque loop (τ⃛_des from the last tick)."""
    k, g = ctrl.K, ctrl.gains
    qddot, qdddot = acceleration_and_jerk(ctrl.model, k, q, qdot, theta, theta_dot)
    tau, tau_dot, tau_ddot = taylor(lambda q_, qd_: rigid(ctrl.rigid, q_, qd_, h_d), (q, qdot), (qdot, qddot),
                                    (qddot, qdddot), g.fd_step)
    d = {"full": 0.0 * q, "first": -(tau_ddot + k * qddot),
         "none": -(tau_ddot + k * qddot) - g.D_tau * tau_dot}[g.feedforward]
    previous = state["_tau_des_ddot_prev"]
    tau_dddot = 0.0 * q if np.isnan(previous).any() else (tau_ddot - previous) / ctrl.dt
    return torque_loop(ctrl, theta, theta_dot, q, qdot, tau, tau_dot, tau_ddot, tau_dddot, qddot, qdddot, d)
