"""The Pinocchio model the controllers use agrees with the MuJoCo plant."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from lc_envs.mujoco_compat import full_inertia, site_jacobian
from tests.conftest import random_link_states

TOL = 1e-9


def _mujoco_at(env, q, qdot):
    d = mujoco.MjData(env.model)
    d.qpos[env.link_qpos] = q
    d.qvel[env.link_dofs] = qdot
    if hasattr(env, "rotor_qpos"):
        d.qpos[env.rotor_qpos] = q  # springs relaxed: no spring force in the bias term
    mujoco.mj_forward(env.model, d)
    return d


def test_mass_matrix_bias_and_gravity_match_mujoco(env, rng):
    dofs = env.link_dofs
    for q, qdot in random_link_states(env, rng, 10):
        d = _mujoco_at(env, q, qdot)
        m_mj = full_inertia(env.model, d)[np.ix_(dofs, dofs)]
        np.testing.assert_allclose(env.dynamics.mass_matrix(q), m_mj, atol=TOL, rtol=0)
        c = env.dynamics.coriolis_matrix(q, qdot)
        bias = c @ qdot + env.dynamics.gravity(q)
        # qfrc_bias is C q̇ + g; MuJoCo's passive forces (damping, springs) are separate
        np.testing.assert_allclose(bias, d.qfrc_bias[dofs], atol=TOL, rtol=0)
        np.testing.assert_allclose(env.dynamics.mass_matrix_inverse(q), np.linalg.inv(m_mj), atol=1e-8, rtol=1e-9)


def test_coriolis_matrix_satisfies_mdot_identity(env, rng):
    h = 1e-6
    for q, qdot in random_link_states(env, rng, 5):
        m_dot = (env.dynamics.mass_matrix(q + h * qdot) - env.dynamics.mass_matrix(q - h * qdot)) / (2 * h)
        c = env.dynamics.coriolis_matrix(q, qdot)
        np.testing.assert_allclose(m_dot, c + c.T, atol=1e-7)


def test_end_effector_jacobian_matches_mujoco(env, rng):
    site_name = "ee" if env.spec.id.startswith("lc_envs/Elastic") else "palm"
    site = env.model.site(site_name).id
    frame = env.dynamics.frame_id(site_name)
    dofs = env.link_dofs
    for q, qdot in random_link_states(env, rng, 10):
        d = _mujoco_at(env, q, qdot)
        jacp, jacr = site_jacobian(env.model, d, site)
        pose, jac, jac_dot = env.dynamics.frame_kinematics(q, qdot, frame)
        np.testing.assert_allclose(pose[:3, 3], d.site_xpos[site], atol=TOL)
        np.testing.assert_allclose(jac[:3], jacp[:, dofs], atol=TOL)
        np.testing.assert_allclose(jac[3:], jacr[:, dofs], atol=TOL)
        # J̇ is the time derivative of J along q̇
        h = 1e-6
        jp = env.dynamics.frame_jacobian(q + h * qdot, frame)[1]
        jm = env.dynamics.frame_jacobian(q - h * qdot, frame)[1]
        np.testing.assert_allclose(jac_dot, (jp - jm) / (2 * h), atol=1e-7)


def test_gravity_follows_mujoco_option(env_id):
    import gymnasium as gym

    env = gym.make(env_id).unwrapped
    np.testing.assert_array_equal(env.dynamics.model.gravity.linear, env.model.opt.gravity)


def test_forward_dynamics_derivatives_match_finite_differences(env, rng):
    q, qdot = next(random_link_states(env, rng, 1))
    tau = rng.standard_normal(len(q))
    qddot, dq, dv, minv = env.dynamics.forward_dynamics_derivatives(q, qdot, tau)
    np.testing.assert_allclose(qddot, env.dynamics.forward_dynamics(q, qdot, tau), atol=1e-10)
    h = 1e-6
    fd = np.column_stack([
        (env.dynamics.forward_dynamics(q + h * e, qdot, tau) - env.dynamics.forward_dynamics(q - h * e, qdot, tau)) / (2 * h)
        for e in np.eye(len(q))
    ])
    np.testing.assert_allclose(dq, fd, atol=1e-5)
    np.testing.assert_allclose(minv, np.linalg.inv(env.dynamics.mass_matrix(q)), atol=1e-9)


def test_perturbed_model_scales_masses_and_keeps_plant(env):
    nominal = env.dynamics
    heavy = nominal.perturbed(mass_scale=1.2)
    np.testing.assert_allclose(heavy.link_masses, 1.2 * nominal.link_masses)
    q = env.task.q_bar
    np.testing.assert_allclose(heavy.mass_matrix(q), 1.2 * nominal.mass_matrix(q), rtol=1e-12)
    np.testing.assert_allclose(heavy.gravity(q), 1.2 * nominal.gravity(q), rtol=1e-12)
    # the nominal model is untouched
    np.testing.assert_allclose(nominal.link_masses, [env.model.body_mass[env.model.jnt_bodyid[env.model.joint(j).id]]
                                                     for j in env.link_joints])
    with pytest.raises(ValueError, match="mass_scale"):
        nominal.perturbed(mass_scale=-1.0)
