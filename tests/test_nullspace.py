"""Identities of the nullspace decomposition (Paper E Sec. III-B, Paper F Sec. II-A)."""

from __future__ import annotations

import mujoco
import numpy as np

from tests.conftest import random_link_states


def test_decomposition_identities(env, rng):
    n = len(env.link_dofs)
    for q, qdot in random_link_states(env, rng, 10, spread=0.2):
        d = env.task.nullspace.evaluate(q, qdot)
        np.testing.assert_allclose(d.J @ d.Z, 0.0, atol=1e-12)  # J Zᵀ = 0
        np.testing.assert_allclose(d.J @ d.M_inv @ d.N, 0.0, atol=1e-10)  # dynamically consistent
        np.testing.assert_allclose(d.J_N @ d.J_N_inv, np.eye(n), atol=1e-10)
        np.testing.assert_allclose(np.linalg.norm(d.Z), 1.0, rtol=1e-14)
        # Λ = J_N⁻ᵀ M J_N⁻¹ is block diagonal with blocks Λx, Λn
        lam = d.J_N_inv.T @ d.M @ d.J_N_inv
        np.testing.assert_allclose(lam, d.Lambda, atol=1e-10)
        # q̇ = J^{+M} ẋ + Zᵀ v, and the kinetic energy splits
        np.testing.assert_allclose(d.J_pinv @ d.xdot + d.Z * d.v, qdot, atol=1e-10)
        ke_x, ke_n = d.kinetic_energy_split()
        np.testing.assert_allclose(ke_x + ke_n, 0.5 * qdot @ d.M @ qdot, rtol=1e-10)
        np.testing.assert_allclose(env.task.nullspace.kinetic_energy_split(q, qdot), (ke_x, ke_n), rtol=1e-9, atol=1e-14)


def test_lambda_x_product_without_forming_it(env, rng):
    """Λx y = (J M⁻¹ Jᵀ)⁻¹ y, from a fresh decomposition (where J is constant Λx is not formed
    yet and the product takes the rank-one form) and from the formed Λx; J⁺ᵀ M J⁺ y, the
    product without the rank-one term, is not it."""
    m = env.task.constraint.dim
    for q, qdot in random_link_states(env, rng, 10, spread=0.2):
        y = rng.standard_normal(m)
        d = env.task.nullspace.evaluate(q, qdot)
        expected = np.linalg.solve(d.J @ np.linalg.inv(d.M) @ d.J.T, y)
        np.testing.assert_allclose(d.Lambda_x_times(y), expected, rtol=1e-9)
        np.testing.assert_allclose(d.Lambda_x @ y, expected, rtol=1e-9)
        np.testing.assert_allclose(d.Lambda_x_times(y), expected, rtol=1e-9)
        assert (d.J_dot_z is None) == env.task.constraint.constant_jacobian
        j_plus = d.J_plus
        assert np.linalg.norm(j_plus.T @ d.M @ j_plus @ y - expected) > 1e-3 * np.linalg.norm(expected)


def test_gamma_blocks_from_the_general_transformation(env, rng):
    """Γ = J_N⁻ᵀ (C − M J_N⁻¹ J̇_N) J_N⁻¹ has Γnx = −Γxnᵀ and the paper's other blocks."""
    for q, qdot in random_link_states(env, rng, 10, spread=0.2):
        d = env.task.nullspace.evaluate(q, qdot)
        jn_dot = np.vstack([d.J_dot, d.N_dot])
        gamma = d.J_N_inv.T @ (d.C - d.M @ d.J_N_inv @ jn_dot) @ d.J_N_inv
        np.testing.assert_allclose(gamma, d.Gamma, atol=1e-9)
        np.testing.assert_allclose(gamma[-1, :-1], -gamma[:-1, -1], atol=1e-9)


def test_transformed_dynamics_reproduce_joint_dynamics(env, rng):
    """Λ [ẍ; v̇] + Γ [ẋ; v] = J_N⁻ᵀ (τ − g) for the q̈ of M q̈ + C q̇ + g = τ."""
    for q, qdot in random_link_states(env, rng, 5, spread=0.2):
        d = env.task.nullspace.evaluate(q, qdot)
        tau = 5.0 * rng.standard_normal(len(q))
        g = env.dynamics.gravity(q)
        qdd = env.dynamics.forward_dynamics(q, qdot, tau)
        acc = np.append(d.J @ qdd + d.J_dot @ qdot, d.N @ qdd + d.N_dot @ qdot)
        lhs = d.Lambda @ acc + d.Gamma @ np.append(d.xdot, d.v)
        np.testing.assert_allclose(lhs, d.J_N_inv.T @ (tau - g), atol=1e-9)


def test_passivity_along_a_simulated_trajectory(env):
    """Λ̇ = Γ + Γᵀ, Λ̇ by central differences of Λ along an unforced MuJoCo trajectory.

    Z must also stay smooth (no sign flip) along the way.
    """
    env.reset(seed=0, options={"initial_state": "random"})
    m, data = env.model, env.data
    h = m.opt.timestep
    states = []
    for _ in range(400):
        states.append(env.link_state())
        mujoco.mj_step(m, data)
    worst, scale = 0.0, 0.0
    z_prev = None
    for k in range(1, len(states) - 1, 20):
        q, qdot = states[k]
        d = env.task.nullspace.evaluate(q, qdot)
        lam_dot = (env.task.nullspace.evaluate(*states[k + 1]).Lambda
                   - env.task.nullspace.evaluate(*states[k - 1]).Lambda) / (2 * h)
        worst = max(worst, np.abs(lam_dot - d.Gamma - d.Gamma.T).max())
        scale = max(scale, np.abs(lam_dot).max())
        if z_prev is not None:
            assert d.Z @ z_prev > 0.9
        z_prev = d.Z
    assert scale > 1e-3, "the trajectory must move for the check to mean anything"
    assert worst < 1e-4 * max(scale, 1.0)


def test_zdot_and_ndot_are_time_derivatives(env, rng):
    h = 1e-6
    for q, qdot in random_link_states(env, rng, 5, spread=0.2):
        d = env.task.nullspace.evaluate(q, qdot)
        dp = env.task.nullspace.evaluate(q + h * qdot, qdot)
        dm = env.task.nullspace.evaluate(q - h * qdot, qdot)
        np.testing.assert_allclose(d.Z_dot, (dp.Z - dm.Z) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(d.N_dot, (dp.N - dm.N) / (2 * h), atol=1e-7)
