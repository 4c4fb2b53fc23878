"""Paper E's controller and the cascaded design checked against their derivations."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from baselines import make_controller
from baselines.derivatives import link_acceleration_and_jerk, taylor_derivatives
from baselines.torque_loop import exact_torque_loop
from tests.conftest import steps

E = "lc_envs/ElasticArm-v0"


def _closed_loop(ctrl, env, seconds, keys=("tau_tilde", "tau_tilde_dot", "eta")):
    obs, _ = env.reset(seed=0)
    ctrl.reset(obs)
    rows, infos = [], []
    for _ in range(steps(env, seconds)):
        u = ctrl.act(obs)
        d = ctrl.diagnostics()
        rows.append({k: d[k] for k in keys if k in d})
        obs, _, _, truncated, info = env.step(u)
        infos.append(info)
        if truncated:
            break
    return rows, infos


def _torque_errors(dt, discretization, seconds=0.4):
    """τ̃ and τ̃̇ over the first ``seconds`` from the paper start, at control period dt."""
    env = gym.make(E, control_dt=dt, physics_dt=min(dt, 2.5e-4), episode_seconds=seconds)
    ctrl = make_controller("elastic-lc", env, discretization=discretization)
    rows, _ = _closed_loop(ctrl, env, seconds)
    return ctrl, np.array([r["tau_tilde"] for r in rows]), np.array([r["tau_tilde_dot"] for r in rows])


def _deviation_from_e15b(dt, discretization):
    """max |τ̃(t) − τ̃_E(15b)(t)| over 0.4 s from τ̃'s initial state, and max |τ̃|."""
    ctrl, tau, tau_dot = _torque_errors(dt, discretization)
    a_cl = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.diag(ctrl.gains.K_tau), -np.diag(ctrl.gains.D_tau)]])
    x0 = np.concatenate([tau[0], tau_dot[0]])
    predicted = np.array([scipy.linalg.expm(a_cl * k * dt) @ x0 for k in range(len(tau))])[:, :3]
    return np.abs(tau - predicted).max(), np.abs(tau).max()


@pytest.mark.parametrize(("discretization", "bound"), [("exact", 0.003), ("zoh", 0.03)])
def test_torque_error_follows_e15b_and_converges_with_the_control_period(discretization, bound):
    """τ̃ = K(θ − η) − τ_d obeys τ̃̈ + D_τ τ̃̇ + K_τ τ̃ = 0 from its initial condition (E(15b),
    with τ̈_d in E(12b)); the sampled-data deviation shrinks as the control period halves."""
    err_1, scale = _deviation_from_e15b(1e-3, discretization)
    err_2, _ = _deviation_from_e15b(5e-4, discretization)
    assert scale > 5.0  # τ̃(0) = Jᵀ K_x x(q0) is large: a real transient
    assert err_1 < bound * scale
    assert err_2 < 0.6 * err_1


def _recurrence_residual(dt, discretization):
    """max over the samples (after the first two) of e_{k+2} − tr Φ e_{k+1} + det Φ e_k, Φ the
    sampled E(15b), relative to max |τ̃|: zero when the samples lie on a solution of E(15b)."""
    ctrl, tau, _ = _torque_errors(dt, discretization)
    k_tau, d_tau = ctrl.gains.K_tau[0], ctrl.gains.D_tau[0]
    phi = scipy.linalg.expm(np.array([[0.0, 1.0], [-k_tau, -d_tau]]) * dt)
    residual = tau[2:] - np.trace(phi) * tau[1:-1] + np.linalg.det(phi) * tau[:-2]
    return np.abs(residual[2:]).max() / np.abs(tau).max()


def test_exact_realization_puts_the_samples_on_solutions_of_e15b():
    """With the exact realization the sampled torque error has E(15b)'s sampled poles: the
    residual of their recurrence is the part of the reference's motion over a period that a
    held torque cannot reach, third order in Δt (measured: 1.2e-4, 1.2e-5, 1.1e-6 of max |τ̃| at
    2, 1, 0.5 ms), also at 2 ms and below the zero-order hold's at every period."""
    residuals = {dt: _recurrence_residual(dt, "exact") for dt in (2e-3, 1e-3, 5e-4)}
    assert residuals[1e-3] < 3e-5
    assert residuals[2e-3] < 3e-4
    assert residuals[1e-3] < residuals[2e-3] / 6 and residuals[5e-4] < residuals[1e-3] / 6
    assert residuals[1e-3] < 0.5 * _recurrence_residual(1e-3, "zoh")


@pytest.mark.slow
def test_zero_order_hold_energy_offset_is_first_order_and_the_exact_one_second():
    """H settles above H_d with a hold (the lagging spring torque injects energy), by an amount
    that halves with the period; the exact realization's error falls four times per halving."""
    offsets = {}
    for discretization in ("exact", "zoh"):
        for dt in (1e-3, 5e-4):
            env = gym.make(E, H_d=1.0, episode_seconds=8.0, control_dt=dt, physics_dt=min(dt, 2.5e-4))
            _, infos = _closed_loop(make_controller("elastic-lc", env, discretization=discretization), env, 8.0)
            offsets[discretization, dt] = np.array([i["H"] for i in infos])[-steps(env, 2.0):].mean() - 1.0
    assert offsets["zoh", 1e-3] > 0.002 and 1.7 < offsets["zoh", 1e-3] / offsets["zoh", 5e-4] < 2.3
    assert abs(offsets["exact", 1e-3]) < 0.05 * offsets["zoh", 1e-3]
    assert abs(offsets["exact", 5e-4]) < abs(offsets["exact", 1e-3]) / 3


def test_derivatives_of_tau_d_match_an_independent_differentiation():
    """τ̇_d, τ̈_d from the model (q̈, q⃛ of E(3a), Taylor-curve differences) against a
    5-point differentiation of τ_d sampled along a fine MuJoCo trajectory with a given η(t)."""
    env = gym.make(E, physics_dt=1e-4, control_dt=1e-4).unwrapped
    ctrl = make_controller("elastic-lc", env)
    env.reset(seed=1, options={"initial_state": "random"})
    m, d = env.model, env.data
    d.ctrl[:] = [3.0, -2.0, 1.0]  # constant motor torques: a smooth trajectory
    h = m.opt.timestep
    omega = 3.0

    def eta_of(t):
        return (env.eta_d + 0.05 * np.sin(omega * t + np.arange(3)), 0.05 * omega * np.cos(omega * t + np.arange(3)),
                -0.05 * omega**2 * np.sin(omega * t + np.arange(3)))

    samples, states = [], []
    for _ in range(41):
        q, qdot = env.link_state()
        theta, theta_dot = d.qpos[env.rotor_qpos].copy(), d.qvel[env.rotor_dofs].copy()
        eta = eta_of(d.time)
        samples.append(ctrl.input_function(q, qdot, eta[0]))
        states.append((q, qdot, theta, theta_dot, eta))
        mujoco.mj_step(m, d)
    samples = np.array(samples)
    for k in (10, 20, 30):
        q, qdot, theta, theta_dot, (eta, eta_dot, eta_ddot) = states[k]
        qdd, qddd = link_acceleration_and_jerk(ctrl.model, ctrl.K, q, qdot, theta, theta_dot)
        _, f_dot, f_ddot = taylor_derivatives(ctrl.input_function, (q, qdot, eta), (qdot, qdd, eta_dot),
                                              (qdd, qddd, eta_ddot), ctrl.gains.fd_step)
        s = samples[k - 2: k + 3]
        ref_dot = (s[0] - 8 * s[1] + 8 * s[3] - s[4]) / (12 * h)
        ref_ddot = (-s[0] + 16 * s[1] - 30 * s[2] + 16 * s[3] - s[4]) / (12 * h * h)
        np.testing.assert_allclose(f_dot, ref_dot, rtol=1e-5, atol=1e-6 * np.abs(ref_dot).max())
        np.testing.assert_allclose(f_ddot, ref_ddot, rtol=1e-4, atol=1e-4 * np.abs(ref_ddot).max())


def test_link_jerk_matches_the_plant():
    env = gym.make(E, physics_dt=1e-4, control_dt=1e-4).unwrapped
    ctrl = make_controller("elastic-lc", env)
    env.reset(seed=2, options={"initial_state": "random"})
    m, d = env.model, env.data
    acc = []
    for _ in range(3):
        q, qdot = env.link_state()
        theta, theta_dot = d.qpos[env.rotor_qpos].copy(), d.qvel[env.rotor_dofs].copy()
        acc.append(link_acceleration_and_jerk(ctrl.model, ctrl.K, q, qdot, theta, theta_dot))
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(acc[-1][0], d.qacc[env.link_dofs], atol=1e-8)
        mujoco.mj_step(m, d)
    jerk_fd = (acc[2][0] - acc[0][0]) / (2 * m.opt.timestep)
    np.testing.assert_allclose(acc[1][1], jerk_fd, rtol=1e-4, atol=1e-3)


def test_alpha_on_the_cross_product_base_is_alpha_over_its_squared_norm(rng):
    """v scales as 1/|Z| and the α torques as 1/|Z|²: α on the unnormalized cross product of
    J's rows is α/|Z_cross|² on the unit base."""
    env = gym.make(E)
    cross = make_controller("elastic-lc", env, alpha=30.0, z_normalization="cross")
    q = env.unwrapped.task.q_bar + 0.1 * rng.standard_normal(3)
    qdot = rng.standard_normal(3)
    jac = cross.task.constraint.value_jacobian(cross.model, q)[1]
    norm = np.linalg.norm(np.cross(jac[0], jac[1]))
    unit = make_controller("elastic-lc", env, alpha=30.0 / norm**2)
    np.testing.assert_allclose(cross.alpha_torque(q, qdot), unit.alpha_torque(q, qdot), rtol=1e-12)
    assert 0.4 < norm < 0.6  # |Z| ≈ 0.49 near q*


@pytest.mark.parametrize("z_normalization", ["unit", "cross"])
def test_alpha_terms_are_power_conserving(rng, z_normalization):
    env = gym.make(E)
    ctrl = make_controller("elastic-lc", env, alpha=30.0, z_normalization=z_normalization)
    for _ in range(20):
        q = env.unwrapped.task.q_bar + 0.3 * rng.standard_normal(3)
        qdot = rng.standard_normal(3)
        tau_alpha = ctrl.alpha_torque(q, qdot)
        assert np.abs(tau_alpha).max() > 1e-3
        assert abs(tau_alpha @ qdot) < 1e-12 * np.abs(tau_alpha).max() * np.abs(qdot).max() * 10


def test_energy_is_regulated_and_the_constraint_holds():
    """Fig. 5-6 in short: H → H_d = 1 J, x → 0."""
    env = gym.make(E, episode_seconds=6.0)
    _, infos = _closed_loop(make_controller("elastic-lc", env), env, 6.0)
    h = np.array([i["H"] for i in infos])
    x = np.array([np.linalg.norm(i["x"]) for i in infos])
    assert abs(h[-steps(env, 1.0):].mean() - 1.0) < 0.01
    assert x[-steps(env, 1.0):].max() < 1e-3


def test_zero_energy_approaches_the_equilibrium():
    """H_d = 0: χ → χ* (q → q̄_x(η_d) = q*, η → η_d). The damping the design injects is
    K_H H̃ times the squared oscillation amplitude, so H decays like 1/t, not exponentially."""
    env = gym.make(E, H_d=0.0, episode_seconds=8.0)
    ctrl = make_controller("elastic-lc", env)
    rows, infos = _closed_loop(ctrl, env, 8.0)
    h = np.array([i["H"] for i in infos])
    windows = h[:steps(env, 8.0)].reshape(8, steps(env, 1.0)).mean(axis=1)
    assert np.all(np.diff(windows[1:]) < 0)  # decreasing, second by second
    assert h[-1] < 0.03 and h[-1] < 0.5 * windows[1]
    assert np.linalg.norm(rows[-1]["eta"] - env.unwrapped.eta_d) < 1e-3


def test_elastic_controller_validates_gains():
    env = gym.make(E)
    with pytest.raises(ValueError, match="K_tau"):
        make_controller("elastic-lc", env, K_tau=-1.0)
    with pytest.raises(ValueError, match="alpha"):
        make_controller("elastic-lc", env, alpha=-3.0)
    with pytest.raises(ValueError, match="feedforward"):
        make_controller("cascaded", env, feedforward="some")
    with pytest.raises(ValueError, match="does not apply"):
        make_controller("elastic-lc", gym.make("lc_envs/FrictionArm-v0"))


def test_exact_torque_loop_sampled_map_is_the_oscillator_with_a_ramp_input():
    """X(Δt) = A X + b u_0 + r u_1 for τ̈ = a (u_0 + u_1 t − τ), against a fine integration."""
    a, dt = 200.0 / 0.6325, 2e-3
    a_mat, b, r, _, _ = exact_torque_loop(a, dt, 1600.0, 64.0)
    x0, u0, u1 = np.array([0.7, -20.0]), 3.0, 500.0
    sol = scipy.integrate.solve_ivp(lambda t, y: [y[1], a * (u0 + u1 * t - y[0])], (0.0, dt), x0, rtol=1e-13,
                                    atol=1e-15)
    np.testing.assert_allclose(a_mat @ x0 + b * u0 + r * u1, sol.y[:, -1], rtol=1e-10)


def test_a_held_pd_torque_loop_at_the_high_gain_diverges_and_the_exact_one_does_not():
    """K_τ = 1e8 (10⁴ rad/s) at 1 ms: a zero-order hold is unstable, the exact loop is not."""
    outcome = {}
    for discretization in ("exact", "zoh"):
        env = gym.make(E, H_d=1.0, episode_seconds=0.5, torque_limit=1e9, max_joint_velocity=1e4)
        ctrl = make_controller("cascaded", env, K_tau=1e8, D_tau=4096.0, discretization=discretization)
        _, infos = _closed_loop(ctrl, env, 0.5)
        outcome[discretization] = infos[-1].get("truncation_reason", "")
    assert outcome["zoh"].startswith("diverged") and outcome["exact"] == "time_limit"


@pytest.mark.parametrize(("k_tau", "d_tau"), [(1600.0, 64.0), (1e4, 160.0), (1e8, 4096.0)])
def test_exact_torque_loop_places_the_sampled_poles(k_tau, d_tau):
    dt = 1e-3
    a_mat, b, _, gain, gamma = exact_torque_loop(200.0 / 0.6325, dt, k_tau, d_tau)
    poles = np.sort_complex(np.linalg.eigvals(a_mat - np.outer(b, gain)))
    target = np.sort_complex(np.exp(np.roots([1.0, d_tau, k_tau]) * dt))
    np.testing.assert_allclose(poles, target, atol=1e-9)
    # Γ is the forced response of the target loop: steady state d/K_τ for a constant d
    phi = scipy.linalg.expm(np.array([[0.0, 1.0], [-k_tau, -d_tau]]) * dt)
    np.testing.assert_allclose(np.linalg.solve(np.eye(2) - phi, gamma), [1.0 / k_tau, 0.0], rtol=1e-6, atol=1e-14)


def _cascade_energy(feedforward, dt, seconds=4.0, k_tau=1e4, d_tau=160.0):
    env = gym.make(E, H_d=1.0, episode_seconds=seconds, control_dt=dt, physics_dt=min(dt, 5e-4), torque_limit=1e9,
                   max_joint_velocity=1e4)
    ctrl = make_controller("cascaded", env, K_tau=k_tau, D_tau=d_tau, feedforward=feedforward)
    _, infos = _closed_loop(ctrl, env, seconds)
    return np.array([i["H"] for i in infos])[-int(1.0 / dt):].mean()


@pytest.mark.slow
def test_exact_discretization_matches_a_five_times_shorter_period():
    """The 1 ms exact discretization reproduces the continuous variant (0.2 ms reference), over
    the last of 3 s (the two agree to 5e-5 there, as after 4 s)."""
    for feedforward in ("none", "full"):
        assert _cascade_energy(feedforward, 1e-3, 3.0) == pytest.approx(_cascade_energy(feedforward, 2e-4, 3.0),
                                                                          rel=2e-3)


def test_cascade_needs_high_gain_or_full_feedforward():
    """Fig. 9: with a PD torque loop the low gain misses H_d, the high gain does not; with
    full feedforward the tracking error obeys E(15b)-like dynamics and the low gain suffices."""
    low = _cascade_energy("none", 1e-3)
    high = _cascade_energy("none", 1e-3, k_tau=1e8, d_tau=4096.0)
    full = _cascade_energy("full", 1e-3)
    assert abs(low - 1.0) > 0.2
    assert abs(high - 1.0) < 0.01 and abs(full - 1.0) < 0.005
