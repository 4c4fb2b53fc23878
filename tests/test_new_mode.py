"""A new residual mode, defined in this file alone: declared action space, an added feature and
its torque law, through ``gym.make``, SB3 training and the harness's rollout, without editing
any module."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3 import TD3
from stable_baselines3.common.evaluation import evaluate_policy

import lc_envs  # noqa: F401
from baselines import make_controller
from baselines.learned import SB3Policy
from baselines.residual_modes import ResidualMode
from eval.trajectory import rollout

RID = "lc_envs/FrictionArmResidual-v0"


class ShoulderOnly(ResidualMode):
    """One entry: a torque on the first joint only, u_1 += scale · a; observes the first joint's
    offset from the base model's equilibrium."""

    name = "shoulder-only"

    def action_size(self) -> int:
        return 1

    def torque(self, action: np.ndarray, obs: np.ndarray) -> np.ndarray:
        u = np.zeros(self.env.plant.action_space.shape[0])
        u[0] = self.scale * float(action[0])
        return u

    def feature_sizes(self) -> list[tuple[str, int]]:
        return [("shoulder_offset", 1)]

    def features(self, obs: np.ndarray) -> list[np.ndarray]:
        return [obs[self._q_slice][:1] - self.env.base.task.q_bar[:1]]


def test_the_mode_declares_the_spaces_and_the_feature():
    env = gym.make(RID, mode=ShoulderOnly(), scale=1.5)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.action_space.shape == (1,)
    slices = env.unwrapped.obs_slices
    assert slices["shoulder_offset"] == slice(26, 27) and env.observation_space.shape == (27,)
    obs, _ = env.reset(seed=2)
    q = obs[slices["q"]]
    assert obs[slices["shoulder_offset"]][0] == q[0] - env.unwrapped.base.task.q_bar[0]


def test_its_torque_is_added_to_the_base_and_zero_is_the_base():
    """u = clip(u_base + [scale · a, 0, ...]) at every tick; a = 0 is friction-lc bit for bit."""
    env = gym.make(RID, mode=ShoulderOnly(), scale=1.5, action_repeat=1, episode_seconds=1.0)
    env.reset(seed=4)
    for a in np.array([0.4, -1.0], dtype=np.float32):
        _, _, _, _, info = env.step(np.array([a]))
        expected = np.clip(info["base_torque"] + np.r_[1.5 * float(a), np.zeros(5)], -100.0, 100.0)
        np.testing.assert_array_equal(env.unwrapped.plant.data.ctrl, expected)
    zero = gym.make(RID, mode=ShoulderOnly(), action_repeat=1, episode_seconds=1.0)
    plant = gym.make("lc_envs/FrictionArm-v0", initial_state="random")
    obs_plant, _ = plant.reset(seed=7)
    zero.reset(seed=7)
    ctrl = make_controller("friction-lc", plant)
    ctrl.reset(obs_plant)
    for _ in range(100):
        obs_plant, *_ = plant.step(ctrl.act(obs_plant))
        obs, *_ = zero.step(np.zeros(1, dtype=np.float32))
        np.testing.assert_array_equal(obs[:13], obs_plant)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_an_agent_trains_and_is_evaluated_on_the_mode():
    env = gym.make(RID, mode=ShoulderOnly(), episode_seconds=0.3)
    model = TD3("MlpPolicy", env, learning_starts=60, batch_size=32, seed=0, policy_kwargs={"net_arch": [16]})
    model.learn(150)
    mean, _ = evaluate_policy(model, env, n_eval_episodes=2)
    policy = SB3Policy(model)
    policy.check_env(env)
    traj = rollout(env, policy, seed=10_000)
    assert np.isfinite(mean) and np.isfinite(traj.total_reward)
    assert traj.steps == 30 and traj.truncation_reason == "time_limit"  # 0.3 s of 10 ms agent steps
    action = model.predict(env.reset(seed=1)[0], deterministic=True)[0]
    assert action.shape == (1,) and abs(float(action[0])) <= 1.0
