"""A copied or pickled environment continues exactly like the original: plain plants (with
observation noise, an actuation delay and pushes pending), a plant with a controller beside
it, and residual environments with an adapting base inside."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

import lc_envs  # noqa: F401
from baselines import make_controller

PLANT_KWARGS = {"initial_state": "random", "obs_noise": 0.001, "action_delay": 2}
CASES = [
    ("lc_envs/FrictionArm-v0", {**PLANT_KWARGS, "pushes": [{"time": 0.1, "joint_impulse": [0.1] * 6}]}),
    ("lc_envs/ElasticArm-v0", PLANT_KWARGS),
    ("lc_envs/FrictionArmResidual-v0", {"base": "friction-lc+adaptation", "mode": "push", "obs_noise": 0.001,
                                        "base_kwargs": {"model_mass_scale": 1.2}}),
    ("lc_envs/ElasticArmResidual-v0", {"base": "elastic-lc+adaptation", "mode": "link", "action_delay": 1}),
]
COPIES = {"deepcopy": copy.deepcopy, "pickle": lambda obj: pickle.loads(pickle.dumps(obj))}


def _continue(env, steps: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(steps):
        a = (0.1 * rng.uniform(-1.0, 1.0, env.action_space.shape)).astype(np.float32)
        obs, reward, _, truncated, info = env.step(a)
        rows.append(np.concatenate([obs, [reward, info["H"]]]))
        if truncated:
            break
    return np.array(rows)


@pytest.mark.parametrize("how", list(COPIES))
@pytest.mark.parametrize(("env_id", "kwargs"), CASES, ids=[c[0].split("/")[1] for c in CASES])
def test_a_copy_continues_bit_for_bit(env_id, kwargs, how):
    env = gym.make(env_id, **kwargs)
    env.reset(seed=3)
    _continue(env, 20, seed=1)  # mid-episode: pending actions, noise stream, adaptation under way
    twin = COPIES[how](env)
    ours, theirs = _continue(env, 150), _continue(twin, 150)
    assert len(ours) == 150
    np.testing.assert_array_equal(ours, theirs)


@pytest.mark.parametrize("how", list(COPIES))
def test_a_copied_plant_and_controller_continue_together(how):
    env = gym.make("lc_envs/FrictionArm-v0", initial_state="random", obs_noise=0.001)
    ctrl = make_controller("friction-lc+adaptation", env, model_mass_scale=1.2)
    obs, _ = env.reset(seed=5)
    ctrl.reset(obs)
    for _ in range(300):
        obs, *_ = env.step(ctrl.act(obs))
    twin_env, twin_ctrl, twin_obs = COPIES[how]((env, ctrl, obs))
    for _ in range(300):
        obs, *_ = env.step(ctrl.act(obs))
        twin_obs, *_ = twin_env.step(twin_ctrl.act(twin_obs))
        assert np.array_equal(obs, twin_obs)
    assert np.array_equal(ctrl.adaptation.link_scale, twin_ctrl.adaptation.link_scale)


def test_the_original_is_untouched_by_its_copy():
    """Stepping the copy does not move the original (no shared MuJoCo buffers)."""
    env = gym.make("lc_envs/ElasticArm-v0", initial_state="random")
    env.reset(seed=0)
    before = env.unwrapped.plant_state()
    twin = copy.deepcopy(env)
    _continue(twin, 50)
    np.testing.assert_array_equal(env.unwrapped.plant_state(), before)


def test_gym_make_of_the_spec_is_the_same_environment():
    env = gym.make("lc_envs/FrictionArmResidual-v0", mode="push", base="friction-lc+adaptation")
    again = gym.make(env.spec)
    for e in (env, again):
        e.reset(seed=9)
    np.testing.assert_array_equal(_continue(env, 100), _continue(again, 100))


@pytest.mark.parametrize("how", list(COPIES))
def test_a_copy_of_a_misfit_gated_residual_continues_with_its_own_base(how):
    """The misfit gate reads the base's adaptation through the environment: a copy reads its own
    copy's, so it opens and acts as in the original (the gate opens within the continuation)."""
    env = gym.make("lc_envs/FrictionArmResidual-v0", base="friction-lc+adaptation", mode="push_target", scale=2.0,
                   rule="push_target-sign-v-integral", gate=[30.0, 100.0], gate_signal="misfit",
                   payload={"mass": 0.5, "offset": [0.0, 0.0, -0.1]})
    env.reset(seed=20000)
    _continue(env, 280, seed=1)  # 2.8 s: the gate not armed yet
    twin = COPIES[how](env)
    assert env.unwrapped.supervision.gate == 0.0
    ours, theirs = _continue(env, 200), _continue(twin, 200)
    np.testing.assert_array_equal(ours, theirs)
    assert env.unwrapped.supervision.gate == twin.unwrapped.supervision.gate == 1.0
    assert twin.unwrapped.supervision._env is twin.unwrapped
