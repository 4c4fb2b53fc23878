"""The environments follow the Gymnasium API and reject bad input with clear errors."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import lc_envs  # noqa: F401


def test_registered_and_pass_both_checkers(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped)
    sb3_check_env(env.unwrapped, warn=True)


def test_observation_layout(env):
    obs, info = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape and obs.dtype == np.float64
    slices = env.obs_slices
    assert obs[slices["H_d"]][0] == info["H_d"]
    q, qdot = env.link_state()
    np.testing.assert_array_equal(obs[slices["q"]], q)
    np.testing.assert_array_equal(obs[slices["qdot"]], qdot)
    covered = sorted(i for s in slices.values() for i in range(s.start, s.stop))
    assert covered == list(range(obs.shape[0]))


def test_info_terms_and_reward(env):
    env.reset(seed=0)
    action = 0.1 * env.action_space.high
    _, reward, terminated, truncated, info = env.step(action)
    assert not terminated and not truncated
    for key in ("H", "H_d", "H_tilde", "x", "xdot", "v", "motor_power", "reward_energy", "reward_constraint",
                "reward_effort", "time"):
        assert key in info
    assert reward == pytest.approx(info["reward_energy"] + info["reward_constraint"] + info["reward_effort"])
    assert info["H_tilde"] == pytest.approx(info["H"] - info["H_d"])
    assert info["reward_effort"] < 0
    np.testing.assert_allclose(info["motor_power"], action.astype(float) @ env.motor_velocity())


@pytest.mark.parametrize("scales", [(None, None), (0.01, 0.001)])
def test_reward_terms_are_the_weighted_losses_of_the_errors(env_id, scales):
    """Quadratic without a scale; with one the Cauchy loss σ² log(1 + e²/σ²): below the quadratic,
    equal to it to first order near zero, and (from the paper start, H̃ and x far above σ)
    orders of magnitude below it."""
    sigma_h, sigma_x = scales
    env = gym.make(env_id, energy_weight=2.0, constraint_weight=3.0, energy_reward_scale=sigma_h,
                   constraint_reward_scale=sigma_x)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(env.action_space.shape))
    e2, x2 = info["H_tilde"] ** 2, float(info["x"] @ info["x"])
    if sigma_h is None:
        assert info["reward_energy"] == pytest.approx(-2.0 * e2)
        assert info["reward_constraint"] == pytest.approx(-3.0 * x2)
        return
    assert info["reward_energy"] == pytest.approx(-2.0 * sigma_h**2 * np.log1p(e2 / sigma_h**2))
    assert info["reward_constraint"] == pytest.approx(-3.0 * sigma_x**2 * np.log1p(x2 / sigma_x**2))
    assert -info["reward_energy"] < 0.1 * 2.0 * e2 and -info["reward_constraint"] < 0.1 * 3.0 * x2


def test_seeding_is_deterministic(env_id):
    def rollout(seed):
        env = gym.make(env_id, initial_state="random")
        obs, _ = env.reset(seed=seed)
        out = [obs]
        rng = np.random.default_rng(0)
        for _ in range(20):
            obs, *_ = env.step(0.01 * env.action_space.high * rng.standard_normal(env.action_space.shape))
            out.append(obs)
        return np.array(out)

    np.testing.assert_array_equal(rollout(7), rollout(7))
    assert not np.array_equal(rollout(7), rollout(8))


@pytest.mark.parametrize("bad", ["nan", "inf", "shape", "text"])
def test_bad_actions_raise(env, bad):
    env.reset(seed=0)
    n = env.action_space.shape[0]
    action = {"nan": np.full(n, np.nan), "inf": np.r_[np.inf, np.zeros(n - 1)], "shape": np.zeros(n + 1),
              "text": ["a"] * n}[bad]
    with pytest.raises(ValueError, match="NaN or inf|shape|motor torques"):
        env.step(action)


def test_actions_are_clipped_to_the_documented_limits(env):
    env.reset(seed=0)
    env.step(10.0 * env.action_space.high)
    np.testing.assert_array_equal(env.data.ctrl, env.torque_limit)


def test_unknown_kwarg_names_the_argument_and_the_accepted_ones(env_id):
    with pytest.raises(TypeError, match=r"'not_a_kwarg'.*accepted: .*H_d"):
        gym.make(env_id, not_a_kwarg=1)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"control_dt": -1.0}, "control_dt"), ({"control_dt": 0.0012}, "whole multiple"),
     ({"H_d": -0.5}, ">= 0"), ({"episode_seconds": 0}, "episode_seconds"), ({"initial_state": "moon"}, "initial_state"),
     ({"torque_limit": [1.0, 2.0]}, "torque_limit"), ({"pushes": [{"time": 1.0}]}, "joint_impulse"),
     ({"pushes": [{"time": 1.0, "site": "nowhere", "impulse": [0, 0, 1]}]}, "unknown site")],
)
def test_impossible_values_raise(env_id, kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, **kwargs)


def test_plant_specific_validation():
    with pytest.raises(ValueError, match="stiffness"):
        gym.make("lc_envs/ElasticArm-v0", stiffness=[200, -1, 200])
    with pytest.raises(ValueError, match="q_star must lie on the submanifold"):
        gym.make("lc_envs/ElasticArm-v0", q_star=[0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="not a minimum"):
        gym.make("lc_envs/ElasticArm-v0", stiffness=5.0)
    with pytest.raises(ValueError, match="coulomb_friction"):
        gym.make("lc_envs/FrictionArm-v0", coulomb_friction=-0.1)
    with pytest.raises(ValueError, match="q_d"):
        gym.make("lc_envs/FrictionArm-v0", q_d=[0.0] * 5)


def test_plant_overrides_reach_mujoco_and_pinocchio():
    env = gym.make("lc_envs/ElasticArm-v0", link_mass=[4.0, 5.0, 6.0], stiffness=300.0, motor_inertia=0.5).unwrapped
    np.testing.assert_allclose(env.dynamics.link_masses, [4.0, 5.0, 6.0])
    np.testing.assert_allclose(env.model.tendon_stiffness, 300.0)
    np.testing.assert_allclose(env.stiffness, 300.0)
    np.testing.assert_allclose(env.motor_inertia, 0.5)
    np.testing.assert_allclose(env.eta_d, env.task.q_bar + env.dynamics.gravity(env.task.q_bar) / 300.0)
    f = gym.make("lc_envs/FrictionArm-v0", mass_scale=1.5, viscous_friction=0.0, coulomb_friction=[1, 2, 3, 4, 5, 6]).unwrapped
    np.testing.assert_allclose(f.model.dof_damping, 0.0)
    np.testing.assert_allclose(f.model.dof_frictionloss, [1, 2, 3, 4, 5, 6])
    np.testing.assert_allclose(f.friction_parameters, -np.r_[np.zeros(6), 1, 2, 3, 4, 5, 6])
    nominal = gym.make("lc_envs/FrictionArm-v0").unwrapped
    np.testing.assert_allclose(f.dynamics.link_masses, 1.5 * nominal.dynamics.link_masses)


def test_task_overrides():
    e = gym.make("lc_envs/ElasticArm-v0", constraint_height=0.7).unwrapped
    np.testing.assert_allclose(e.task.constraint.value(e.dynamics, e.task.q_bar), 0.0, atol=1e-12)
    p, _ = e.dynamics.frame_pose(e.task.q_bar, e.task.constraint.frame)
    assert p[2] == pytest.approx(0.7) and p[0] == pytest.approx(0.0, abs=1e-9)
    shifted = e.eta_d + np.array([0.05, 0.0, -0.05])
    e2 = gym.make("lc_envs/ElasticArm-v0", constraint_height=0.7, eta_d=shifted).unwrapped
    np.testing.assert_array_equal(e2.eta_d, shifted)
    np.testing.assert_allclose(e2.task.potential.gradient(e2.task.q_bar) @ e2.task.nullspace.evaluate(
        e2.task.q_bar, np.zeros(3), gamma=False).Z, 0.0, atol=1e-9)
    f = gym.make("lc_envs/FrictionArm-v0", coupling=3.0, k_n=20.0, q_d=[0.1, -0.2, 0, -1.0, 0, 0]).unwrapped
    x = f.task.constraint.value(f.dynamics, np.array([0.2, -0.2, 0, -0.7, 0, 0]))
    np.testing.assert_allclose(x, [0, 0, 0, 0, 0], atol=1e-12)  # elbow moved 3x the shoulder
    assert f.task.potential.stiffness == 20.0


def test_reset_options(env):
    obs, _ = env.reset(seed=0, options={"initial_state": "equilibrium"})
    np.testing.assert_allclose(obs[env.obs_slices["q"]], env.task.q_bar)
    q = env.task.q_bar + 0.01
    obs, _ = env.reset(options={"q": q, "qdot": np.ones(len(q))})
    np.testing.assert_allclose(obs[env.obs_slices["q"]], q)
    np.testing.assert_allclose(obs[env.obs_slices["qdot"]], 1.0)
    with pytest.raises(TypeError, match="reset option"):
        env.reset(options={"warp": 1})


def test_energy_schedule_in_observation():
    env = gym.make("lc_envs/ElasticArm-v0", H_d=[[0, 1.0], [0.005, 0.0]], control_dt=0.001).unwrapped
    obs, _ = env.reset(seed=0)
    h_d = env.obs_slices["H_d"]
    assert obs[h_d][0] == 1.0
    for _ in range(5):
        obs, *_ = env.step(np.zeros(3))
    assert obs[h_d][0] == 0.0


def test_joint_impulse_changes_velocity_by_minv_p(env):
    n = len(env.link_dofs)
    impulse = np.linspace(0.2, 0.5, n)
    pushed = gym.make(env.spec.id, pushes=[{"time": 0.0, "joint_impulse": impulse.tolist()}]).unwrapped
    pushed.reset(seed=0, options={"initial_state": "equilibrium"})
    q, _ = pushed.link_state()
    pushed.pushes.apply_due(pushed.model, pushed.data)
    _, qdot = pushed.link_state()
    np.testing.assert_allclose(pushed.dynamics.mass_matrix(q) @ qdot, impulse, atol=1e-10)


def test_cartesian_push_during_an_episode():
    env = gym.make("lc_envs/FrictionArm-v0", pushes=[{"time": 0.0105, "site": "palm", "impulse": [0.0, 1.0, 0.0]}]).unwrapped
    env.reset(seed=0, options={"initial_state": "equilibrium"})
    speeds = []
    for _ in range(15):
        env.step(env.dynamics.gravity(env.link_state()[0]))
        speeds.append(np.abs(env.link_state()[1]).max())
    assert max(speeds[:10]) < 1e-6 < speeds[11]


def test_divergence_truncates_with_a_reason():
    env = gym.make("lc_envs/ElasticArm-v0", physics_dt=0.05, control_dt=0.05, max_joint_velocity=50.0)
    env.reset(seed=0)
    for _ in range(200):
        obs, reward, terminated, truncated, info = env.step(env.action_space.high)
        if truncated:
            break
    assert truncated and not terminated
    assert info["truncation_reason"].startswith("diverged")
    assert np.all(np.isfinite(obs))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(3))


def test_episode_truncates_at_episode_seconds(env_id):
    env = gym.make(env_id, episode_seconds=0.01)
    env.reset(seed=0)
    steps = 0
    truncated = False
    while not truncated:
        *_, truncated, info = env.step(np.zeros(env.action_space.shape))
        steps += 1
    assert steps == 10 and info["truncation_reason"] == "time_limit"


def test_rgb_render_is_not_blank(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    env.close()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frame.std() > 10.0


def test_observation_noise_is_seeded_and_leaves_info_exact():
    env = gym.make("lc_envs/FrictionArm-v0", obs_noise=0.01).unwrapped
    obs, info = env.reset(seed=4)
    q, _ = env.link_state()
    noise = obs[env.obs_slices["q"]] - q
    assert 0.001 < np.abs(noise).max() < 0.05
    assert obs[env.obs_slices["H_d"]][0] == info["H_d"]  # H_d is not noised
    again, _ = gym.make("lc_envs/FrictionArm-v0", obs_noise=0.01).unwrapped.reset(seed=4)
    np.testing.assert_array_equal(obs, again)
    with pytest.raises(ValueError, match="obs_noise"):
        gym.make("lc_envs/FrictionArm-v0", obs_noise=-1.0)


def test_action_delay_applies_earlier_actions():
    env = gym.make("lc_envs/ElasticArm-v0", action_delay=2).unwrapped
    env.reset(seed=0)
    applied = []
    for k in range(4):
        env.step(np.full(3, float(k + 1)))
        applied.append(env.data.ctrl.copy())
    np.testing.assert_array_equal(np.array(applied)[:, 0], [0.0, 0.0, 1.0, 2.0])
    assert [a[0] for a in env.pending_actions()] == [3.0, 4.0]
    env.reset(seed=0, options={"pending_actions": [np.full(3, 7.0), np.full(3, 8.0)]})
    env.step(np.zeros(3))
    assert env.data.ctrl[0] == 7.0
    for bad in (-1, 1.5, "two"):
        with pytest.raises((ValueError, TypeError), match="action_delay"):
            gym.make("lc_envs/ElasticArm-v0", action_delay=bad)
