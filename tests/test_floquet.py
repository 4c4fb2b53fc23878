"""The Floquet estimate against systems whose multipliers are known."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from baselines import make_controller
from eval.floquet import closed_loop_floquet, return_map_jacobian


def _mass_spring(m, k, k_h, h_d, dt):
    """Paper E Sec. II: m q̈ + K_H H̃ q̇ + k q = 0, integrated with RK4."""
    state = {"x": np.zeros(2)}

    def f(x):
        q, qdot = x
        h = 0.5 * (m * qdot * qdot + k * q * q)
        return np.array([qdot, -(k_h * (h - h_d) * qdot + k * q) / m])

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


def test_rigid_law_energy_multiplier_on_the_frictionless_arm():
    """FrictionArm without friction, rigid-lc: on the submanifold dH̃/dt = −K_H v² H̃, so one
    multiplier is exp(−K_H ∮ v² dt) along the reference orbit."""
    env = gym.make("lc_envs/FrictionArm-v0", viscous_friction=0.0, coulomb_friction=0.0, episode_seconds=1e4,
                   control_dt=5e-4, physics_dt=5e-4)
    ctrl = make_controller("rigid-lc", env)
    result = closed_loop_floquet(env, ctrl, settle_seconds=6.0)
    orbit = env.unwrapped.task.reference_orbit(0.2)
    v = orbit.qdot @ orbit.direction  # q̇ = Zᵀ v with ‖Z‖ = 1; Z varies not for this constant-J constraint
    integral = np.trapezoid(v**2, np.linspace(0, orbit.period, len(v)))
    expected = np.exp(-ctrl.gains.K_H * integral)
    assert np.min(np.abs(np.abs(result.multipliers) - expected)) < 0.02 * expected
    assert result.max_magnitude < 1.0
    assert result.period == pytest.approx(orbit.period, rel=0.02)


def test_no_multiplier_without_oscillation():
    env = gym.make("lc_envs/FrictionArm-v0", H_d=0.0, episode_seconds=1e4)
    assert closed_loop_floquet(env, make_controller("friction-lc", env), settle_seconds=1.0) is None
