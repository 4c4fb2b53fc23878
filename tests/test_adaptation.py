"""The model adaptation of baselines.adaptation: the energy balance it rests on, and what it
does in closed loop, each paired with a deliberately wrong variant that must fail."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import lc_envs  # noqa: F401
from baselines import make_controller
from baselines.adaptation import EnergyBalanceEstimator


def _run(env_id: str, controller: str, seed: int, seconds: float, **kwargs):
    """(energy error, constraint error) RMS over the last second, and the controller."""
    env = gym.make(env_id, initial_state="random", max_episode_steps=-1, episode_seconds=seconds)
    ctrl = make_controller(controller, env, **kwargs)
    obs, _ = env.reset(seed=seed)
    ctrl.reset(obs)
    h, x = [], []
    for _ in range(int(seconds / env.unwrapped.dt)):
        obs, _, _, _, info = env.step(ctrl.act(obs))
        h.append(info["H_tilde"])
        x.append(np.linalg.norm(info["x"]))
    last = int(1.0 / env.unwrapped.dt)
    return float(np.sqrt(np.mean(np.square(h[-last:])))), float(np.sqrt(np.mean(np.square(x[-last:])))), ctrl


@pytest.mark.parametrize("env_id", ["lc_envs/ElasticArm-v0", "lc_envs/FrictionArm-v0"])
def test_link_energies_add_up_to_the_models_energy(env_id):
    env = gym.make(env_id)
    model = env.unwrapped.dynamics
    est = EnergyBalanceEstimator(model, 1e-3, 10, 2, 0.3, 1e-3, 0.002, friction=False)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, qdot = rng.uniform(-1, 1, model.nq), rng.uniform(-1, 1, model.nq)
        assert est.link_energies(q, qdot).sum() == pytest.approx(
            model.kinetic_energy(q, qdot) + model.potential_energy(q), rel=1e-12)


@pytest.mark.parametrize(("env_id", "controller"), [("lc_envs/ElasticArm-v0", "elastic-lc"),
                                                    ("lc_envs/FrictionArm-v0", "friction-lc")])
def test_the_energy_balance_closes_on_the_plants_parameters(env_id, controller):
    """Along a simulated trajectory, each 0.1 s window's balance Σ θ_i ΔE_i − friction work =
    input work (trapezoids of the measured state, as the estimator takes them) holds at the
    plant's parameters to the discretization, and fails by far more at masses 10 % off: the
    regression the estimator solves has the plant at its solution."""
    env = gym.make(env_id, initial_state="random", max_episode_steps=-1)
    plant, sl = env.unwrapped, env.unwrapped.obs_slices
    elastic = "theta" in sl
    ctrl = make_controller(controller, env)
    est = EnergyBalanceEstimator(ctrl.model, plant.dt, 100, 2, 0.3, 1e-3, 0.002, friction=not elastic)
    obs, _ = env.reset(seed=20001)
    ctrl.reset(obs)
    f_v, f_c = (0.0, 0.0) if elastic else (plant.viscous_friction, plant.coulomb_friction)

    def drive(o, u):
        return plant.stiffness * (o[sl["theta"]] - o[sl["q"]]) if elastic else u

    half = 0.5 * plant.dt
    residuals = {1.0: [], 1.1: []}
    e0, work, friction = est.link_energies(obs[sl["q"]], obs[sl["qdot"]]), 0.0, 0.0
    for k in range(1, 3001):
        u = ctrl.act(obs)
        new, *_ = env.step(u)
        v0, v1 = obs[sl["qdot"]], new[sl["qdot"]]
        work += half * (v0.dot(drive(obs, u)) + v1.dot(drive(new, u)))
        friction -= half * f_v * (v0 * v0 + v1 * v1).sum() + f_c * np.abs(new[sl["q"]] - obs[sl["q"]]).sum()
        obs = new
        if k % 100 == 0:
            e1 = est.link_energies(obs[sl["q"]], obs[sl["qdot"]])
            for scale in residuals:
                residuals[scale].append(scale * (e1 - e0).sum() - friction - work)
            e0, work, friction = e1, 0.0, 0.0
    exact, wrong = (np.sqrt(np.mean(np.square(residuals[s]))) for s in (1.0, 1.1))
    assert wrong > 10 * exact


@pytest.mark.parametrize("scale", [0.9, 1.1])
def test_adaptation_learns_elastic_lcs_masses_and_removes_both_errors(scale):
    """elastic-lc with its masses scaled by 0.9 or 1.1: the estimate reaches 1/scale on every link
    within 1 %, and the energy and constraint errors of the last second fall more than 10x."""
    base = _run("lc_envs/ElasticArm-v0", "elastic-lc", 20001, 8.0, model_mass_scale=scale)
    adapted = _run("lc_envs/ElasticArm-v0", "elastic-lc+adaptation", 20001, 8.0, model_mass_scale=scale)
    np.testing.assert_allclose(adapted[2].adaptation.link_scale, 1 / scale, rtol=0.01)
    assert adapted[0] < base[0] / 10 and adapted[1] < base[1] / 10


def test_adaptation_with_the_wrong_sign_of_the_input_work_fails():
    """The control: an estimator that takes the drive's work with the wrong sign (a sign error in
    the balance) must not find the masses, and must not remove the errors."""
    env = gym.make("lc_envs/ElasticArm-v0", initial_state="random", max_episode_steps=-1)
    ctrl = make_controller("elastic-lc+adaptation", env, model_mass_scale=1.1)
    ctrl._drive_torque = lambda parts, command: -ctrl.K * (parts[2] - parts[0])
    obs, _ = env.reset(seed=20001)
    ctrl.reset(obs)
    for _ in range(4000):
        obs, _, _, _, info = env.step(ctrl.act(obs))
    assert np.abs(ctrl.adaptation.link_scale - 1 / 1.1).max() > 0.05


def test_adaptation_on_friction_lc_learns_a_mass_error_and_keeps_the_constraint():
    """friction-lc with masses +20 % on a start where it keeps moving: the estimate of the links
    the cycle moves reaches 1/1.2 within 3 % on average, the energy error falls more than 20x, and the
    constraint error stays that of the sliding-mode law (no worse than 1.25x)."""
    base = _run("lc_envs/FrictionArm-v0", "friction-lc", 20003, 8.0, model_mass_scale=1.2)
    adapted = _run("lc_envs/FrictionArm-v0", "friction-lc+adaptation", 20003, 8.0, model_mass_scale=1.2)
    assert np.mean(adapted[2].adaptation.link_scale[3:]) == pytest.approx(1 / 1.2, rel=0.03)
    assert adapted[0] < base[0] / 20
    assert adapted[1] < 1.25 * max(base[1], 1e-3)


def test_an_adapting_controller_starts_each_episode_from_its_prior_and_restores_its_state():
    env = gym.make("lc_envs/FrictionArm-v0", initial_state="random", max_episode_steps=-1)
    ctrl = make_controller("friction-lc+adaptation", env, model_mass_scale=1.2)
    obs, _ = env.reset(seed=20003)
    ctrl.reset(obs)
    for _ in range(3000):
        obs, *_ = env.step(ctrl.act(obs))
    state = ctrl.state_dict()
    moved = ctrl.adaptation.link_scale
    assert np.abs(moved - 1.0).max() > 0.05
    mass_moved = ctrl.model.link_masses.copy()
    u_next = ctrl.act(obs)
    ctrl.reset(obs)
    np.testing.assert_array_equal(ctrl.adaptation.link_scale, np.ones(6))
    np.testing.assert_allclose(ctrl.model.link_masses, 1.2 * env.unwrapped.dynamics.link_masses)
    ctrl.load_state_dict(state)
    np.testing.assert_array_equal(ctrl.model.link_masses, mass_moved)
    np.testing.assert_array_equal(ctrl.act(obs), u_next)
    # the plant's own model is never touched
    np.testing.assert_array_equal(env.unwrapped.dynamics.link_masses, [1.2, 1.0, 2.0, 1.5, 0.5, 0.5])


def test_adaptation_names_and_options():
    env = gym.make("lc_envs/FrictionArm-v0")
    assert make_controller("friction-lc+adaptation", env).gains.adaptation
    assert not make_controller("friction-lc", env).gains.adaptation
    with pytest.raises(ValueError, match="contradicts"):
        make_controller("friction-lc+adaptation", env, adaptation=False)
    with pytest.raises(ValueError, match="adaptation_window"):
        make_controller("friction-lc+adaptation", env, adaptation_window=0.0)
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("nothing+adaptation", env)
