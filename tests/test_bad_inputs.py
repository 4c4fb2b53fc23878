"""Bad input gets a clear error naming the argument: environments, controllers and residual
environments (the command-line tools: tests/test_bad_cli_inputs.py)."""

from __future__ import annotations

import copy
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from baselines import make_controller
from baselines.learned import LearnedPolicy
from baselines.protocol import make_policy
from baselines.residual import ResidualEnv, ZeroResidual
from eval.trajectory import rollout

E, F = "lc_envs/ElasticArm-v0", "lc_envs/FrictionArm-v0"

# --- gym.make ---------------------------------------------------------------------------------

MAKE = [
    (F, {"not_a_kwarg": 1}, TypeError, "not_a_kwarg"),
    (F, {"H_d": "0.2"}, ValueError, "H_d"),
    (F, {"H_d": True}, ValueError, "H_d"),
    (F, {"H_d": -1.0}, ValueError, "H_d"),
    (F, {"H_d": [[1.0, 0.2]]}, ValueError, "start at time 0"),
    (F, {"H_d": [[0.0, 1.0], [0.0, 2.0]]}, ValueError, "increasing"),
    (F, {"H_d": float("nan")}, ValueError, "H_d"),
    (F, {"H_d": [[0.0, 1.0], [2.0]]}, ValueError, "H_d"),
    (F, {"control_dt": "0.002"}, ValueError, "control_dt"),
    (F, {"control_dt": 0.0}, ValueError, "control_dt"),
    (F, {"control_dt": 1e-9, "physics_dt": 1e-9}, ValueError, "control_dt"),
    (F, {"physics_dt": -1.0}, ValueError, "physics_dt"),
    (F, {"control_dt": 0.0012}, ValueError, "whole multiple"),
    (F, {"episode_seconds": 1e-4}, ValueError, "episode_seconds"),
    (F, {"episode_seconds": 0}, ValueError, "episode_seconds"),
    (F, {"initial_state": "moon"}, ValueError, "initial_state"),
    (F, {"initial_state": ["paper"]}, ValueError, "initial_state"),
    (F, {"reset_noise_scale": -0.1}, ValueError, "reset_noise_scale"),
    (F, {"torque_limit": [1.0, 2.0]}, ValueError, "torque_limit"),
    (F, {"torque_limit": 0.0}, ValueError, "torque_limit"),
    (F, {"max_joint_velocity": 0.0}, ValueError, "max_joint_velocity"),
    (F, {"obs_noise": -1.0}, ValueError, "obs_noise"),
    (F, {"action_delay": 1.5}, ValueError, "action_delay"),
    (F, {"action_delay": True}, ValueError, "action_delay"),
    (F, {"action_delay": -1}, ValueError, "action_delay"),
    (F, {"energy_weight": -1.0}, ValueError, "energy_weight"),
    (F, {"energy_reward_scale": 0.0}, ValueError, "energy_reward_scale"),
    (F, {"constraint_reward_scale": -1.0}, ValueError, "constraint_reward_scale"),
    (F, {"pushes": [{"time": 1.0}]}, ValueError, "joint_impulse"),
    (F, {"pushes": [{"time": 1.0, "site": "nowhere", "impulse": [0, 0, 1]}]}, ValueError, "unknown site"),
    (F, {"pushes": ["push"]}, ValueError, "pushes"),
    (F, {"pushes": [{"time": -1.0, "joint_impulse": [0.1] * 6}]}, ValueError, "time"),
    (E, {"stiffness": [200, -1, 200]}, ValueError, "stiffness"),
    (E, {"q_star": [0.0, 0.0, 0.0]}, ValueError, "q_star"),
    (E, {"stiffness": 5.0}, ValueError, "not a minimum"),
    (E, {"q_star": [1.0, -2.0, 1.0], "eta_d": [1.0, -2.0, 1.0]}, ValueError, "not both"),
    (E, {"constraint_height": 2.0}, ValueError, "constraint_height"),
    (F, {"coulomb_friction": -0.1}, ValueError, "coulomb_friction"),
    (F, {"q_d": [0.0] * 5}, ValueError, "q_d"),
    (F, {"mass_scale": 0.0}, ValueError, "mass_scale"),
    (F, {"k_n": 0.0}, ValueError, "k_n"),
]


@pytest.mark.parametrize(("env_id", "kwargs", "error", "match"), MAKE, ids=[f"{i}" for i in range(len(MAKE))])
def test_gym_make(env_id, kwargs, error, match):
    with pytest.raises(error, match=match):
        gym.make(env_id, **kwargs)


def test_a_push_after_the_episode_warns():
    with pytest.warns(UserWarning, match="never applied"):
        gym.make(F, episode_seconds=2.0, pushes=[{"time": 5.0, "joint_impulse": [0.1] * 6}])


# --- step and reset ---------------------------------------------------------------------------

@pytest.mark.parametrize(("action", "match"), [(np.full(6, np.nan), "NaN or inf"), (np.r_[np.inf, np.zeros(5)],
                                                                                      "NaN or inf"),
                                               (np.zeros(7), "shape"), (["a"] * 6, "motor torques")])
def test_step(action, match):
    env = gym.make(F).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)


def test_step_outside_an_episode():
    env = gym.make(F, episode_seconds=0.002).unwrapped
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(6))
    env.reset(seed=0)
    env.step(np.zeros(6))
    env.step(np.zeros(6))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(6))


@pytest.mark.parametrize(("options", "error", "match"), [
    ([1, 2], TypeError, "options"),
    ({"warp": 1}, TypeError, "reset option"),
    ({"initial_state": "moon"}, ValueError, "initial_state"),
    ({"q": [1.0, 2.0]}, ValueError, "options\\['q'\\]"),
    ({"qdot": [1e14] * 6}, ValueError, "options\\['qdot'\\]"),
    ({"pending_actions": [np.zeros(6)]}, ValueError, "pending_actions"),
])
def test_reset(options, error, match):
    env = gym.make(F).unwrapped
    with pytest.raises(error, match=match):
        env.reset(seed=0, options=options)


def test_a_diverged_step_has_every_info_key():
    env = gym.make(E, physics_dt=0.05, control_dt=0.05, max_joint_velocity=50.0)
    _, info0 = env.reset(seed=0)
    for _ in range(200):
        _, _, _, truncated, info = env.step(env.action_space.high)
        if truncated:
            break
    assert info["diverged"] and info["truncation_reason"].startswith("diverged")
    assert set(info0) <= set(info) and np.isnan(info["H"]) and np.isnan(info["x"]).all()


@pytest.mark.filterwarnings("ignore")
@pytest.mark.parametrize(("env_id", "kwargs", "options", "steps", "warning"), [
    (F, {}, {"q": [1e11] * 6}, 1, "BADQPOS"),  # MuJoCo resets at t = 0: the clock reaches its target all the same
    (F, {"pushes": [{"time": 0.0, "joint_impulse": [1e12] * 6}]}, None, 1, "BADQVEL"),
    (E, {"pushes": [{"time": 0.5, "joint_impulse": [1e12, 0.0, 0.0]}]}, None, 501, "BADQVEL"),
])
def test_a_state_mujoco_resets_ends_the_episode_at_the_true_time(env_id, kwargs, options, steps, warning):
    """MuJoCo meets a huge state by resetting it and counting a warning; the episode ends as
    diverged at the step where that happened, with the time of that step (not MuJoCo's reset clock)."""
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0, options=options)
    dt = env.unwrapped.dt
    for k in range(1, steps + 1):
        _, _, _, truncated, info = env.step(np.zeros(env.action_space.shape))
        assert truncated == (k == steps), k
    assert info["diverged"] and warning in info["truncation_reason"]
    assert info["time"] == pytest.approx(steps * dt) and f"before t={steps * dt:.4f} s" in info["truncation_reason"]


# --- controllers ------------------------------------------------------------------------------

@pytest.mark.parametrize(("name", "env_id", "options", "error", "match"), [
    ("pid", F, {}, ValueError, "unknown controller"),
    ("elastic-lc", F, {}, ValueError, "does not apply"),
    ("rigid-lc", F, {"K_q": 1.0}, TypeError, "'K_q'"),
    ("rigid-lc", F, {"K_H": -1.0}, ValueError, "K_H"),
    ("rigid-lc", F, {"K_H": "5"}, ValueError, "K_H"),
    ("friction-lc", F, {"kappa": 0.0}, ValueError, "kappa"),
    ("friction-lc", F, {"D_s": [1.0, 2.0]}, ValueError, "D_s"),
    ("rigid-lc", F, {"K_x": -np.eye(5)}, ValueError, "K_x"),
    ("friction-lc", F, {"projection": "yes"}, ValueError, "projection"),
    ("friction-lc", F, {"model_mass_scale": [1.0, 1.0]}, ValueError, "model_mass_scale"),
    ("cascaded", E, {"feedforward": "some"}, ValueError, "feedforward"),
    ("cascaded", E, {"discretization": "euler"}, ValueError, "discretization"),
    ("elastic-lc", E, {"discretization": "rk4"}, ValueError, "discretization"),
    ("elastic-lc", E, {"alpha": -3.0}, ValueError, "alpha"),
    ("elastic-lc", E, {"z_normalization": "none"}, ValueError, "z_normalization"),
    ("elastic-lc", E, {"eta_d": [0.0, 0.0]}, ValueError, "eta_d"),
    ("elastic-lc", E, {"eta_d": [3.0, 3.0, 3.0]}, ValueError, "has no constrained minimum"),
])
def test_make_controller(name, env_id, options, error, match):
    with pytest.raises(error, match=match):
        make_controller(name, gym.make(env_id), **options)


@pytest.mark.parametrize("env", [None, "lc_envs/FrictionArm-v0", 42])
def test_make_controller_needs_an_environment(env):
    with pytest.raises(TypeError, match="lc_envs environment"):
        make_controller("rigid-lc", env)


def test_controller_input_is_checked_and_its_state_never_poisoned():
    env = gym.make(F)
    ctrl = make_controller("friction-lc", env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(RuntimeError, match="reset"):
        ctrl.act(obs)  # before reset
    ctrl.reset(obs)
    before = ctrl.state_dict()
    for bad, match in ((np.full(13, np.nan), "NaN or inf"), (np.zeros(12), "shape"), (np.r_[obs[:-1], -1.0], "H_d"),
                       (["x"] * 13, "array of numbers")):
        with pytest.raises(ValueError, match=match):
            ctrl.act(bad)
    after = ctrl.state_dict()
    assert all(np.array_equal(before[k], after[k]) for k in before)
    fresh = make_controller("friction-lc", env)
    fresh.reset(obs)
    np.testing.assert_array_equal(ctrl.act(obs), fresh.act(obs))
    with pytest.raises(ValueError, match="the state lacks s_d"):
        ctrl.load_state_dict({k: v for k, v in before.items() if k != "s_d"})
    with pytest.raises(ValueError, match="lacks _adaptation"):
        make_controller("friction-lc+adaptation", env).load_state_dict(before)


_EVERY_CONTROLLER = [(F, "friction-lc"), (F, "friction-lc+adaptation"), (F, "rigid-lc"), (F, "rigid-lc+adaptation"),
                     (E, "elastic-lc"), (E, "elastic-lc+adaptation"), (E, "cascaded"), (E, "cascaded+adaptation")]


@pytest.mark.parametrize(("env_id", "name"), _EVERY_CONTROLLER)
@pytest.mark.parametrize("speed", [1e155, 1e100])
def test_a_tick_that_fails_leaves_the_controller_exactly_as_before(env_id, name, speed):
    """Mid-episode (past a closed window of the adaptation), one observation with finite but
    absurd velocities: the tick raises ValueError (torques or energy balance beyond floating
    point, 1e155 overflowing the law and 1e100 only the balance's sums), and the controller,
    its estimator and model included, is exactly as before: its state is bit-identical and its
    next torques equal those of a twin that never saw the bad observation."""
    env = gym.make(env_id, initial_state="random")
    ctrl = make_controller(name, env, model_mass_scale=1.1)
    obs, _ = env.reset(seed=3)
    ctrl.reset(obs)
    for _ in range(250):
        obs, *_ = env.step(ctrl.act(obs))
    twin = copy.deepcopy(ctrl)
    before = ctrl.state_dict()
    bad = obs.copy()
    bad[env.unwrapped.obs_slices["qdot"]] = speed
    try:
        ctrl.act(bad)
    except ValueError:
        pass
    else:  # a law that stays finite there must at least not poison itself: the check below
        assert speed == 1e100 and ctrl.adaptation is None, f"{name} accepted velocities of {speed} rad/s"
        return
    after = ctrl.state_dict()
    assert before.keys() == after.keys() and all(np.array_equal(before[k], after[k]) for k in before)
    for _ in range(120):
        u = ctrl.act(obs)
        np.testing.assert_array_equal(u, twin.act(obs))
        obs, *_ = env.step(u)


@pytest.mark.parametrize(("env_id", "kwargs", "error", "match"), [
    ("lc_envs/Arm-v0", {"plant_id": F}, TypeError, "'plant_id'"),
    ("lc_envs/FrictionArmResidual-v0", {"plant_id": E}, TypeError, "'plant_id'"),
    (F, {"action_delay": 10**7}, ValueError, "action_delay must be shorter than the episode"),
    (F, {"H_d": 1e308}, ValueError, "H_d must be at most"),
    (E, {"H_d": [[0.0, 1.0], [5.0, 1e200]]}, ValueError, "H_d must be at most"),
    (F, {"width": 100_000, "render_mode": "rgb_array"}, ValueError, r"width \(pixels\)"),
])
def test_keywords_that_would_mean_something_else_are_refused(env_id, kwargs, error, match):
    with pytest.raises(error, match=match):
        gym.make(env_id, **kwargs)


@pytest.mark.parametrize(("name", "kwargs", "match"), [
    ("friction-lc+adaptation", {"adaptation_window": 0.01}, r"adaptation_window \(0.01 s\) must be longer"),
    ("friction-lc+adaptation", {"adaptation_window": 0.5005}, "even number .* the nearest is 0.5 s"),
    ("elastic-lc+adaptation", {"adaptation_blend": 0.003}, "even number .* got 0.003 s"),
    ("friction-lc", {"adaptation_window": 0.2}, "the model adaptation, which is off"),
])
def test_adaptation_windows_are_what_was_asked(name, kwargs, match):
    env = gym.make(F if name.startswith("friction") else E)
    with pytest.raises(ValueError, match=match):
        make_controller(name, env, **kwargs)
    make_controller(name.removesuffix("+adaptation") + "+adaptation", env, adaptation_window=0.2)


def test_a_controller_meets_the_environment_it_was_built_for():
    friction = make_controller("friction-lc", gym.make(F))
    with pytest.raises(ValueError, match="built for lc_envs/FrictionArm-v0, not for lc_envs/ElasticArm-v0"):
        rollout(gym.make(E, episode_seconds=0.01), friction, 0)
    with pytest.raises(ValueError, match="built for"):
        ResidualEnv(gym.make(E), friction, 1.0)


# --- wrappers ---------------------------------------------------------------------------------

@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"mode": "bogus"}, ValueError, "mode"),
    ({"action_repeat": 0}, ValueError, "action_repeat"),
    ({"scale": -1.0}, ValueError, "scale"),
    ({"base": 42}, ValueError, "base"),
    ({"base": "none", "base_kwargs": {"K_H": 1.0}}, ValueError, "base_kwargs"),
    ({"base_kwargs": {"K_q": 1.0}}, TypeError, "K_q"),
    ({"bogus": 1}, TypeError, "unknown keyword"),
    ({"mode": "model"}, ValueError, "mode must be one of"),
    ({"base": "none", "mode": "push"}, ValueError, "acts through a base controller"),
    ({"base": "friction-lc+adaptation", "base_kwargs": {"adaptation_prior": -0.1}}, ValueError, "adaptation_prior"),
    ({"base": "friction-lc+adaptation", "base_kwargs": {"adaptation": False}}, ValueError, "contradicts"),
])
def test_residual_env(kwargs, error, match):
    with pytest.raises(error, match=match):
        gym.make("lc_envs/FrictionArmResidual-v0", **kwargs)


def test_wrapper_arguments_and_actions():
    plant = gym.make(F)
    with pytest.raises(ValueError, match="zero-residual acts in a residual environment"):
        ZeroResidual(plant)
    with pytest.raises(ValueError, match="mode"):
        ResidualEnv(plant, "friction-lc", 1.0, mode="joint")
    with pytest.raises(ValueError, match="base_state"):
        ResidualEnv(plant, "none", 1.0, base_state=True)
    with pytest.raises(ValueError, match="base_state must be true or false"):
        ResidualEnv(plant, "friction-lc", 1.0, base_state="false")
    with pytest.raises(ValueError, match="target_scale"):
        ResidualEnv(plant, "friction-lc", 1.0, mode="link_target", mode_kwargs={"target_scale": 2.0})
    env = gym.make("lc_envs/FrictionArmResidual-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.full(6, np.nan))


# --- any valid keywords make an environment whose info has the documented keys ----------------------

INFO_KEYS = {"time", "H", "H_d", "H_tilde", "x", "xdot", "v", "motor_power", "torque_sq_integral", "motor_work_pos",
             "peak_torque", "reward_energy", "reward_constraint", "reward_effort", "diverged"}

keywords = st.fixed_dictionaries({}, optional={
    "H_d": st.one_of(st.floats(0.0, 2.0), st.just([[0.0, 0.5], [0.01, 0.1]])),
    "control_dt": st.sampled_from([1e-3, 2e-3, 5e-3]),
    "initial_state": st.sampled_from(["paper", "equilibrium", "random"]),
    "reset_noise_scale": st.floats(0.0, 0.2),
    "obs_noise": st.floats(0.0, 0.01),
    "action_delay": st.integers(0, 3),
    "torque_limit": st.floats(1.0, 1000.0),
    "episode_seconds": st.floats(0.01, 5.0),
    "energy_weight": st.floats(0.0, 10.0),
}).filter(  # a delay as long as the episode is refused (the motors would apply nothing of the policy)
    lambda kw: kw.get("action_delay", 0) * kw.get("control_dt", 1e-3) < kw.get("episode_seconds", 1.0))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(env_id=st.sampled_from([E, F]), kwargs=keywords, seed=st.integers(0, 2**16))
def test_valid_keywords_make_a_working_environment(env_id, kwargs, seed):
    env = gym.make(env_id, **kwargs)
    obs, info = env.reset(seed=seed)
    assert env.observation_space.contains(obs) and INFO_KEYS <= set(info)
    for _ in range(3):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert INFO_KEYS <= set(info) and obs.shape == env.observation_space.shape
        if truncated:
            break


@pytest.mark.parametrize("wrap", [lambda e: gym.wrappers.RescaleAction(e, -1.0, 1.0),
                                  lambda e: gym.wrappers.ClipAction(e),
                                  lambda e: gym.wrappers.NormalizeObservation(e),
                                  lambda e: gym.wrappers.TransformObservation(e, lambda o: 2 * o, e.observation_space)])
def test_a_policy_refuses_a_wrapper_that_transforms_actions_or_observations(wrap):
    """An action or observation wrapper between the environment and the plant (or residual
    environment) is named and refused by the controllers, the residual environment, the rules
    and the learned policies; wrappers that pass both through are accepted."""
    with pytest.raises(ValueError, match=r"between the environment and FrictionArmEnv transforms"):
        make_controller("friction-lc", wrap(gym.make(F)))
    with pytest.raises(ValueError, match="between the environment and FrictionArmEnv"):
        ResidualEnv(wrap(gym.make(F)), base="friction-lc", scale=1.0)
    residual = wrap(gym.make("lc_envs/FrictionArmResidual-v0", mode="push"))
    with pytest.raises(ValueError, match="between the environment and ResidualEnv"):
        make_policy("push-sign-v", residual)
    with pytest.raises(ValueError, match="between the environment and ResidualEnv"):
        ZeroResidual(residual)
    ctrl = make_controller("friction-lc", gym.make(F))
    with pytest.raises(ValueError, match="between the environment and FrictionArmEnv"):
        ctrl.check_env(wrap(gym.make(F)))
    learned = LearnedPolicy(Path(__file__).resolve().parents[1] / "eval" / "policies" / "friction-lc-residual")
    with pytest.raises(ValueError, match="between the environment and ResidualEnv"):
        learned.check_env(wrap(gym.make("lc_envs/FrictionArmResidual-v0", **learned.config["env_kwargs"])))
    plain = gym.wrappers.RecordEpisodeStatistics(gym.make(F))
    make_controller("friction-lc", plain).check_env(plain)
