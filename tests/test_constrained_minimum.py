"""q̄_x(η) of Paper E (10): on the submanifold, stationary along it, and its minimum."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from lc_envs.constrained_minimum import ConstrainedMinimizer, ConstrainedMinimumError
from lc_envs.constraints import project_to_submanifold
from lc_envs.potentials import ElasticPotential


@pytest.fixture
def elastic():
    return gym.make("lc_envs/ElasticArm-v0").unwrapped


def _along(env, q, s):
    """A point of the submanifold reached from q by moving s along Z and projecting back."""
    _, jac = env.task.constraint.value_jacobian(env.dynamics, q)
    z = np.linalg.svd(jac)[2][-1]
    return project_to_submanifold(env.task.constraint, env.dynamics, q + s * z)


def test_default_equilibrium_is_the_constrained_minimum(elastic):
    task = elastic.task
    q_star = task.q_bar
    np.testing.assert_allclose(task.constraint.value(elastic.dynamics, q_star), 0.0, atol=1e-12)
    np.testing.assert_allclose(q_star, [np.pi / 3, -2 * np.pi / 3, np.pi / 3], atol=1e-10)
    # η_d = q* + K⁻¹ g(q*): ∇U(η_d, q*) = 0, the unconstrained minimum too
    np.testing.assert_allclose(task.potential.gradient(q_star), 0.0, atol=1e-10)


@pytest.mark.parametrize("shift", [np.array([0.1, -0.05, 0.02]), np.array([-0.3, 0.2, 0.25])])
def test_qbar_x_solves_x_and_n_and_minimizes(elastic, shift):
    env = elastic
    potential = ElasticPotential(env.dynamics, env.stiffness, env.eta_d + shift)
    solver = ConstrainedMinimizer(env.dynamics, env.task.constraint)
    q_bar = solver.solve(potential, env.task.q_bar)
    residual = solver.residual(potential, q_bar)
    assert np.linalg.norm(residual) <= 1e-10  # x = 0 and n = Z ∇U = 0
    # not stationary unconstrained: the constraint matters for this η
    assert np.linalg.norm(potential.gradient(q_bar)) > 1e-3
    u_bar = potential.value(q_bar)
    for s in (-0.2, -0.05, -1e-3, 1e-3, 0.05, 0.2):
        q = _along(env, q_bar, s)
        assert potential.value(q) > u_bar


def test_continuation_fallback_from_a_bad_warm_start(elastic):
    env = elastic
    target = env.eta_d + np.array([0.4, -0.4, 0.4])
    potential = ElasticPotential(env.dynamics, env.stiffness, target)
    solver = ConstrainedMinimizer(env.dynamics, env.task.constraint, max_iter=3)
    bad_start = np.array([2.5, 2.0, -2.0])
    assert solver.newton(potential, bad_start) is None

    def set_eta(s):
        potential.eta = env.eta_d + s * (target - env.eta_d)

    q_bar = solver.solve(potential, bad_start, continuation=(set_eta, env.task.q_bar))
    np.testing.assert_array_equal(potential.eta, target)
    assert np.linalg.norm(solver.residual(potential, q_bar)) <= 1e-10


def test_failure_is_reported(elastic):
    env = elastic
    potential = ElasticPotential(env.dynamics, env.stiffness, env.eta_d)
    solver = ConstrainedMinimizer(env.dynamics, env.task.constraint, max_iter=1)
    with pytest.raises(ConstrainedMinimumError):
        solver.solve(potential, np.array([2.5, 2.0, -2.0]))
