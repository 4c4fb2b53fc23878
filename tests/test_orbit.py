"""The reference orbit, the phase-free orbit distance, period and amplitude."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import scipy.integrate

from eval.metrics import oscillation_period_amplitude


@pytest.fixture(params=[("lc_envs/FrictionArm-v0", 0.2), ("lc_envs/ElasticArm-v0", 1.0)], ids=["friction", "elastic"])
def env_and_orbit(request):
    env_id, h_d = request.param
    env = gym.make(env_id)
    return env, env.unwrapped.task.reference_orbit(h_d)


def test_orbit_lies_on_the_submanifold_at_h_d(env_and_orbit):
    env, orbit = env_and_orbit
    task = env.unwrapped.task
    for q, qdot in zip(orbit.q[::50], orbit.qdot[::50], strict=True):
        kinetic, x, xdot, _ = task.nullspace.velocities(q, qdot)
        assert kinetic + task.potential_energy(q) == pytest.approx(orbit.H_d, rel=1e-8)
        assert np.linalg.norm(x) < 1e-10 and np.linalg.norm(xdot) < 1e-10
    np.testing.assert_allclose(orbit.q[0], orbit.q[-1])
    assert env.unwrapped.task.reference_orbit(orbit.H_d) is orbit  # cached


def test_distance_is_zero_on_the_orbit_whatever_the_phase(env_and_orbit):
    """States of an independent integration of the orbit dynamics, started at another phase."""
    env, orbit = env_and_orbit
    task = env.unwrapped.task
    ns = task.nullspace
    n = orbit.q.shape[1]

    def rhs(_t, y):
        q, v = y[:n], y[n]
        z = ns.evaluate(q, np.zeros(n), gamma=False).Z
        dec = ns.evaluate(q, z * v)
        return np.append(dec.Z * v, -(dec.Gamma_n * v + dec.Z @ task.potential.gradient(q)) / dec.Lambda_n)

    k = 737
    z = ns.evaluate(orbit.q[k], np.zeros(n), gamma=False).Z
    y0 = np.append(orbit.q[k], z @ orbit.qdot[k])
    times = np.sort(np.random.default_rng(0).uniform(0, orbit.period, 25))
    sol = scipy.integrate.solve_ivp(rhs, (0, orbit.period), y0, t_eval=times, rtol=1e-11, atol=1e-12)
    qs = sol.y[:n].T
    qds = np.array([ns.evaluate(q, np.zeros(n), gamma=False).Z * v for q, v in zip(qs, sol.y[n], strict=True)])
    assert orbit.distance(qs, qds).max() < 1e-5


def test_distance_grows_with_the_distance_from_the_orbit(env_and_orbit):
    env, orbit = env_and_orbit
    rng = np.random.default_rng(1)
    k = rng.integers(0, len(orbit.q) - 1, 20)
    direction = rng.standard_normal(orbit.q.shape[1])
    direction /= np.linalg.norm(direction)
    previous = np.zeros(len(k))
    for eps in (1e-4, 1e-3, 1e-2):
        d = orbit.distance(orbit.q[k] + eps * direction, orbit.qdot[k])
        assert np.all(d > previous) and np.all(d <= eps * (1 + 1e-9))
        previous = d
    # a velocity offset counts divided by ω
    d = orbit.distance(orbit.q[k], orbit.qdot[k] + 1e-3 * direction)
    assert np.all(d <= 1e-3 / orbit.omega * (1 + 1e-9)) and np.all(d > 0)


def test_period_and_amplitude_of_the_reference_motion(env_and_orbit):
    env, orbit = env_and_orbit
    # three periods of the reference, sampled in time
    t = np.concatenate([np.linspace(0, orbit.period, len(orbit.q))[:-1] + i * orbit.period for i in range(3)])
    q = np.concatenate([orbit.q[:-1]] * 3)
    period, amplitude = oscillation_period_amplitude(t, q, orbit)
    assert period == pytest.approx(orbit.period, rel=1e-3)
    s = (orbit.q - orbit.q_bar) @ orbit.direction
    assert amplitude == pytest.approx(0.5 * (s.max() - s.min()))
    assert oscillation_period_amplitude(t, np.tile(orbit.q_bar, (len(t), 1)), orbit) == (None, None)


def test_equilibrium_orbit_for_zero_energy():
    env = gym.make("lc_envs/FrictionArm-v0")
    orbit = env.unwrapped.task.reference_orbit(0.0)
    q_d = env.unwrapped.task.q_bar
    assert orbit.period is None
    assert orbit.distance(q_d, np.zeros(6))[0] == 0.0
    assert orbit.distance(q_d + 0.01, np.zeros(6))[0] == pytest.approx(0.01 * np.sqrt(6))
