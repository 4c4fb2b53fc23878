"""The Floquet estimate against systems whose multipliers are known."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from baselines import make_controller
from eval.contraction import contraction_rate
from eval.floquet import checked_floquet, closed_loop_floquet, return_map_jacobian


def _mass_spring(m, k, k_h, h_d, dt, kick=0.0):
    """Paper E Sec. II: m q̈ + K_H H̃ q̇ + k q = u, integrated with RK4; ``kick`` adds a sampled
    sign function u = −kick·sgn(H̃ rounded to 1e-4 J) q̇, a map that is not differentiable."""
    state = {"x": np.zeros(2)}

    def f(x):
        q, qdot = x
        h = 0.5 * (m * qdot * qdot + k * q * q)
        switch = kick * np.sign(np.round((h - h_d) / 1e-4)) * qdot
        return np.array([qdot, -(k_h * (h - h_d) * qdot + k * q + switch) / m])

    def set_state(x):
        state["x"] = np.array(x, dtype=float)

    def step():
        x = state["x"]
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        state["x"] = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return state["x"]

    return set_state, step


@pytest.mark.parametrize("k_h", [0.0, 0.5, 2.0])
def test_mass_spring_multiplier(k_h):
    """Linearized about the orbit, δH̃ decays as exp(−K_H ∫ q̇² dt) per period, with
    ∫₀ᵀ q̇² dt = H_d T / m: the non-trivial multiplier is exp(−K_H H_d T / m)."""
    m, k, h_d, dt = 2.0, 8.0, 0.5, 1e-3
    period = 2 * np.pi * np.sqrt(m / k)
    set_state, step = _mass_spring(m, k, k_h, h_d, dt)
    x_star = np.array([0.0, np.sqrt(2 * h_d / m)])  # on the orbit, at the section q = 0 going up
    result = return_map_jacobian(set_state, step, lambda x: x[0], x_star, dt, period, delta=1e-6)
    expected = np.exp(-k_h * h_d * period / m)
    assert result.period == pytest.approx(period, rel=1e-6)
    assert result.max_magnitude == pytest.approx(expected, rel=1e-4)
    assert np.abs(result.multipliers[1]) < 1e-6  # the trivial multiplier, replaced by 0 by the section


@pytest.mark.parametrize("k_h", [0.5, 2.0])
def test_the_contraction_of_finite_perturbations_is_the_multiplier_on_a_smooth_orbit(k_h):
    """Finite perturbations of the mass-spring cycle, followed over several periods, shrink by
    exp(−K_H H_d T / m) per period, the multiplier; each followed perturbation says so."""
    m, k, h_d, dt = 2.0, 8.0, 0.5, 1e-3
    period = 2 * np.pi * np.sqrt(m / k)
    set_state, step = _mass_spring(m, k, k_h, h_d, dt)
    x_star = np.array([0.0, np.sqrt(2 * h_d / m)])
    rate, check = contraction_rate(set_state, step, lambda x: x[0], x_star, dt, period)
    expected = np.exp(-k_h * h_d * period / m)
    assert rate == pytest.approx(expected, rel=0.01) and check["reason"] is None and check["n"] >= 3
    assert expected * 0.98 <= check["min"] <= check["max"] <= expected * 1.02


def test_no_contraction_is_found_where_there_is_none():
    """The control: without energy feedback (K_H = 0) a perturbation of the energy stays; the
    rate is 1, not a contraction."""
    m, k, h_d, dt = 2.0, 8.0, 0.5, 1e-3
    period = 2 * np.pi * np.sqrt(m / k)
    set_state, step = _mass_spring(m, k, 0.0, h_d, dt)
    rate, _ = contraction_rate(set_state, step, lambda x: x[0], np.array([0.0, np.sqrt(2 * h_d / m)]), dt, period)
    assert rate == pytest.approx(1.0, abs=1e-3)


@pytest.mark.slow
def test_rigid_law_energy_multiplier_on_the_frictionless_arm():
    """FrictionArm without friction, rigid-lc: on the submanifold dH̃/dt = −K_H v² H̃, so one
    multiplier is exp(−K_H ∮ v² dt) along the reference orbit."""
    env = gym.make("lc_envs/FrictionArm-v0", viscous_friction=0.0, coulomb_friction=0.0, episode_seconds=1e4,
                   max_episode_steps=-1, control_dt=5e-4, physics_dt=5e-4)
    ctrl = make_controller("rigid-lc", env)
    result = closed_loop_floquet(env, ctrl, settle_seconds=6.0, contraction=False)
    orbit = env.unwrapped.task.reference_orbit(0.2)
    v = orbit.qdot @ orbit.direction  # q̇ = Zᵀ v with ‖Z‖ = 1; Z varies not for this constant-J constraint
    integral = np.trapezoid(v**2, np.linspace(0, orbit.period, len(v)))
    expected = np.exp(-ctrl.gains.K_H * integral)
    assert np.min(np.abs(np.abs(result.multipliers) - expected)) < 0.02 * expected
    assert result.max_magnitude < 1.0
    assert result.period == pytest.approx(orbit.period, rel=0.02)


def test_no_multiplier_without_oscillation():
    env = gym.make("lc_envs/FrictionArm-v0", H_d=0.0, episode_seconds=1e4, max_episode_steps=-1)
    assert closed_loop_floquet(env, make_controller("friction-lc", env), settle_seconds=1.0) is None


def _floquet(env_id, controller, settle, contraction=False, **env_kwargs):
    env = gym.make(env_id, episode_seconds=1e4, max_episode_steps=-1, initial_state="random", **env_kwargs)
    return closed_loop_floquet(env, make_controller(controller, env), settle_seconds=settle, seed=0,
                               contraction=contraction)


@pytest.mark.slow
def test_the_same_orbit_gives_the_same_multiplier_whatever_the_settling():
    """10 and 20 s of settling reach the same orbit; its multiplier agrees within 5 %, with
    the decay of a perturbation followed over several periods, and within 10 % with the
    contraction rate of finite perturbations in random directions. (A check of the estimate,
    on elastic-lc's orbit; the cascade's costs as much again and checks nothing more.)"""
    results = [_floquet("lc_envs/ElasticArm-v0", "elastic-lc", settle, contraction=settle == 10.0)
               for settle in (10.0, 20.0)]
    values = [r.floquet_max for r in results]
    assert all(v is not None for v in values), [r.check for r in results]
    assert max(values) <= 1.05 * min(values) and max(values) < 1.0
    for r in results:
        assert abs(r.check["decay_rate"] - r.floquet_max) <= 0.05 * r.floquet_max
    assert abs(results[0].contraction - results[0].floquet_max) <= 0.1 * results[0].floquet_max


@pytest.mark.slow
def test_stick_slip_makes_the_multiplier_undefined_and_says_so():
    """friction-lc with Coulomb friction: the largest multiplier depends on the perturbation size
    (stick-slip, sampled sign switches), so floquet_max is null with that reason, the same after
    10 and 20 s; the contraction rate of finite perturbations exists there (the orbit
    attracts them); rigid-lc there sustains no oscillation at all."""
    results = [_floquet("lc_envs/FrictionArm-v0", "friction-lc", settle, contraction=settle == 10.0)
               for settle in (10.0, 20.0)]
    for r in results:
        assert r.floquet_max is None and "not differentiable" in r.check["reason"]
        assert 0.0 < r.check["decay_rate"] < 1.0  # the orbit still attracts a finite perturbation
    rate, check = results[0].contraction, results[0].contraction_check
    assert rate is not None and 0.0 < check["min"] <= rate <= check["max"] < 1.0 and check["n"] >= 3, check
    assert _floquet("lc_envs/FrictionArm-v0", "rigid-lc", 10.0) is None


def test_the_check_rejects_a_map_whose_derivative_depends_on_the_perturbation():
    """A deliberately non-smooth map: the mass-spring system with a sign switch in its input
    makes the two Jacobians disagree; the smooth one passes."""
    m, k, h_d, dt = 2.0, 8.0, 0.5, 1e-3
    period = 2 * np.pi * np.sqrt(m / k)
    x_star = np.array([0.0, np.sqrt(2 * h_d / m)])
    for kick, passes in ((0.0, True), (0.2, False)):
        set_state, step = _mass_spring(m, k, 0.5, h_d, dt, kick=kick)
        result = checked_floquet(set_state, step, lambda x: x[0], x_star, dt, period, contraction=False)
        assert result.check["passed"] is passes, result.check


@pytest.mark.slow
def test_an_adapting_design_gets_no_multiplier_but_the_reason():
    """elastic-lc+adaptation on the nominal plant: the model moves only along combinations of
    link scales whose posterior deviation is below a threshold, a switch that a perturbation
    of one size crosses and of another does not. The return map is not differentiable there;
    the check says so (the Jacobians at two perturbation sizes differ) instead of passing a
    number, where the base alone gets its checked multiplier
    (test_the_same_orbit_gives_the_same_multiplier_whatever_the_settling)."""
    env = gym.make("lc_envs/ElasticArm-v0", max_episode_steps=-1, episode_seconds=30.0)
    result = closed_loop_floquet(env, make_controller("elastic-lc+adaptation", env), settle_seconds=6.0,
                                 contraction=False)
    assert result is not None and not result.check["passed"]
    assert "not differentiable" in result.check["reason"] or "disagrees" in result.check["reason"]


def test_a_plant_randomized_case_gets_no_multiplier_but_the_reason():
    """A residual environment that draws a new plant at every reset has no one return map: the
    case's estimate is null with the reason, and its rollouts still run."""
    from eval.case import Case
    from eval.runner import case_floquet

    case = Case("randomized", "lc_envs/FrictionArmResidual-v0", "push-sign-v",
                {"mode": "push", "episode_seconds": 0.2, "plant_randomization": {"payload_mass": [0.0, 0.5]}})
    result = case_floquet(case, 0)
    assert result["floquet_max"] is None and result["contraction_rate"] is None
    assert "plant_randomization" in result["floquet_check"]["reason"]
