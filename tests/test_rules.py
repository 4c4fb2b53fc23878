"""The hand-written residual rules do what their derivation says, and a deliberately wrong
rule (the opposite sign) fails the same check.

- ``push-sign-v``: under twice the default friction friction-lc lets the arm stop (H → 0);
  the push with the motion (+1 at rest) restarts it and holds it near H_d, pushing against
  the motion does not.
- ``link_target-integral``: under link friction elastic-lc's proportional energy loop leaves a
  steady deficit; the integral of the base's own deficit raises its target and removes most
  of it, the opposite integral makes it larger.
- ``push_target-sign-v-integral``: under twice the friction the gated push holds friction-lc's
  model below H_d (the dead band); the integral on the target removes most of that deficit,
  the opposite integral makes it larger.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import lc_envs  # noqa: F401
from baselines.protocol import make_policy, policy_names
from baselines.rules import RULES, EnergyIntegral, SignPush, SignPushIntegral


class _PushAgainst(SignPush):
    name = "push-against-v"

    def act(self, obs):
        return -super().act(obs)


def _of_surplus(rule: type[EnergyIntegral]) -> type[EnergyIntegral]:
    """The integral rule with the opposite sign: it integrates the base's surplus."""

    class OfSurplus(rule):
        name = f"{rule.name}-of-surplus"

        def __init__(self, env):
            super().__init__(env)
            self._gain = -self._gain

    return OfSurplus


_IntegralOfSurplus = _of_surplus(EnergyIntegral)


def _tail_mean(env, policy, value, seconds: float = 6.0, seed: int = 3) -> float:
    """The mean of ``value(obs, info)`` over the last second of an episode."""
    obs, _ = env.reset(seed=seed)
    policy.reset(obs)
    steps = int(round(seconds / (env.unwrapped.action_repeat * env.unwrapped.plant.control_dt)))
    tail = []
    for k in range(steps):
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        if k >= steps - steps // int(seconds):
            tail.append(value(obs, info))
        if terminated or truncated:
            break
    return float(np.mean(tail))


def _final_energy(env, policy) -> float:
    """The plant's mean energy [J] over the last second (the metric side: the plant's exact H)."""
    return _tail_mean(env, policy, lambda obs, info: info["H"])


def _mean_base_error(env, policy) -> float:
    """The base's own energy error H̃_base [J] (the observation side) on the mean over the last second."""
    index = env.unwrapped.obs_slices["H_tilde_base"].start
    return _tail_mean(env, policy, lambda obs, info: obs[index])


def test_sign_push_restarts_an_arm_that_friction_stops():
    env = gym.make("lc_envs/FrictionArmResidual-v0", base="friction-lc", mode="push", scale=2.0, viscous_friction=0.5,
                   coulomb_friction=0.5, episode_seconds=6.0)
    h_d = env.unwrapped.plant.task.schedule(0.0)
    assert _final_energy(env, make_policy("zero-residual", env)) < 0.01 * h_d  # the base stalls
    assert _final_energy(env, make_policy("push-sign-v", env)) == pytest.approx(h_d, rel=0.1)
    assert _final_energy(env, _PushAgainst(env)) < 0.01 * h_d


def test_energy_integral_removes_the_bases_steady_deficit():
    env = gym.make("lc_envs/ElasticArmResidual-v0", base="elastic-lc", mode="link_target", link_viscous_friction=0.2,
                   link_coulomb_friction=0.2, episode_seconds=6.0)
    h_d = env.unwrapped.plant.task.schedule(0.0)
    base = abs(_final_energy(env, make_policy("zero-residual", env)) - h_d)
    assert base > 0.005 * h_d  # the proportional loop's deficit under friction it does not model
    assert abs(_final_energy(env, make_policy("link_target-integral", env)) - h_d) < 0.5 * base
    assert abs(_final_energy(env, _IntegralOfSurplus(env)) - h_d) > 2.0 * base


def test_rules_are_policies_by_name_and_refuse_another_mode():
    env = gym.make("lc_envs/FrictionArmResidual-v0", mode="nullspace")
    assert set(RULES) <= set(policy_names())
    with pytest.raises(ValueError, match="acts in mode 'push' or 'push_target'"):
        make_policy("push-sign-v", env)
    with pytest.raises(ValueError, match="takes no options"):
        make_policy("push-sign-v", env, gain=2.0)
    with pytest.raises(ValueError, match="residual environment"):
        make_policy("link_target-integral", gym.make("lc_envs/ElasticArm-v0"))


def test_energy_integral_state_round_trips():
    env = gym.make("lc_envs/ElasticArmResidual-v0", base="elastic-lc", mode="link_target", episode_seconds=1.0)
    rule = make_policy("link_target-integral", env)
    obs, _ = env.reset(seed=0)
    rule.reset(obs)
    for _ in range(5):
        obs, *_ = env.step(rule.act(obs))
    state = rule.state_dict()
    after = rule.act(obs)
    rule.load_state_dict(state)
    np.testing.assert_array_equal(rule.act(obs), after)
    assert after[-1] != 0.0 and np.all(after[:-1] == 0.0)


def test_sign_push_integral_removes_the_deficit_the_gate_leaves():
    env = gym.make("lc_envs/FrictionArmResidual-v0", base="friction-lc", mode="push_target", scale=2.0,
                   viscous_friction=0.5, coulomb_friction=0.5, episode_seconds=6.0)
    h_d = env.unwrapped.plant.task.schedule(0.0)
    push = _mean_base_error(env, SignPush(env))  # the target unshifted: the gated push alone
    assert push < -0.03 * h_d  # the dead band's deficit
    assert abs(_mean_base_error(env, make_policy("push_target-sign-v-integral", env))) < 0.5 * abs(push)
    assert _mean_base_error(env, _of_surplus(SignPushIntegral)(env)) < 2.0 * push
