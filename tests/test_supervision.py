"""The rule and the gate of a residual environment (baselines.supervision): with the gate closed the
design is its rule bit for bit, the gate reads the base's own constraint error (closed on the
nominal plant once the start's transient has passed, open under a payload the base's model
lacks), and the environment's state round-trips through ``reset`` options."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import lc_envs  # noqa: F401
from baselines import supervision
from baselines.conditions import get_condition
from baselines.rules import RULES

RID = "lc_envs/ElasticArmResidual-v0"
_KWARGS = {"base": "elastic-lc", "mode": "link_target", "scale": 12.0, "base_state": True, "episode_seconds": 5.0}
_RULE = "link_target-integral"


def _random_actions(env: gym.Env, n: int, seed: int = 7) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (n, *env.action_space.shape)).astype(np.float32)


@pytest.mark.parametrize(("gate", "same"), [([10.0, 20.0], True), ([0.0, 1e-9], False)])
def test_a_closed_gate_is_the_rule_bit_for_bit(gate, same):
    """A gate that never opens (x_low above any constraint error) leaves the rule alone, whatever the
    agent does: the plant moves as under the rule as a policy; one that is always open once armed
    (the wrong check) lets the agent's random actions through from then on."""
    supervised = gym.make(RID, **_KWARGS, rule=_RULE, gate=gate)
    plain = gym.make(RID, **_KWARGS)
    rule = RULES[_RULE](plain)
    n = plain.observation_space.shape[0]
    obs_s, _ = supervised.reset(seed=3)
    obs_p, _ = plain.reset(seed=3)
    rule.reset(obs_p)
    equal = [np.array_equal(obs_s[:n], obs_p)]
    for action in _random_actions(supervised, 250):
        obs_s, *_ = supervised.step(action)
        obs_p, *_ = plain.step(rule.act(obs_p))
        equal.append(np.array_equal(obs_s[:n], obs_p))
    armed = round(supervision.GATE_ARMING_TIME / 0.01)  # agent steps of 10 ms
    assert all(equal[:armed + 1])
    assert all(equal) if same else not any(equal[armed + 2:])
    assert supervised.observation_space.shape[0] == n + 1 + supervised.action_space.shape[0]


def _gate_trace(condition: str) -> np.ndarray:
    kwargs = {**_KWARGS, "rule": _RULE, "gate": [0.005, 0.01]}
    if condition != "nominal":
        kwargs = get_condition(condition).residual_env_kwargs(kwargs)
    env = gym.make(RID, **kwargs)
    obs, _ = env.reset(seed=20000)
    index = env.unwrapped.obs_slices["gate"].start
    gates = [obs[index]]
    for _ in range(env.unwrapped.episode_steps):
        obs, _, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape, np.float32))
        gates.append(obs[index])
        if terminated or truncated:
            break
    return np.array(gates)


@pytest.mark.parametrize("arming", [supervision.GATE_ARMING_TIME, 0.0])
def test_the_gate_opens_where_the_base_misses_its_submanifold_and_only_there(arming, monkeypatch):
    """elastic-lc's filtered constraint error leaves the armed gate shut on the nominal plant for the
    whole episode, with observation noise too, and open from the arming on under a payload its
    model lacks (x about 0.037). A gate armed at once (the wrong one) opens in the start's
    transient on the nominal plant."""
    monkeypatch.setattr(supervision, "GATE_ARMING_TIME", arming)
    nominal, noisy, payload = (_gate_trace(c) for c in ("nominal", "obs-noise", "payload-1.5kg"))
    armed = round(supervision.GATE_ARMING_TIME / 0.01)  # the residual id's agent period is 10 ms
    if arming == 0.0:
        assert nominal.max() > 0.5
        return
    assert nominal.max() == 0.0 and noisy.max() == 0.0
    assert payload[:armed].max() == 0.0 and payload[armed:].min() == 1.0


def test_the_rule_and_the_gate_round_trip_through_reset_options():
    """Saving the plant, the base and the supervision at a step and resetting to them gives the
    same continuation; without the supervision's state (the rule's integral, the filter) the
    continuation differs."""
    env = gym.make(RID, **_KWARGS, rule=_RULE, gate=[0.005, 0.01], max_episode_steps=-1)
    residual = env.unwrapped
    plant = residual.plant
    actions = _random_actions(env, 120)
    env.reset(seed=5)
    for action in actions[:60]:
        env.step(action)
    state = plant.plant_state()
    options = {k: state[s] for k, s in plant.obs_slices.items() if k != "H_d"}
    base_state, supervision_state = residual.base_state_dict(), residual.supervision_state_dict()
    pending = plant.pending_actions()
    assert not pending  # no delay: nothing else to restore
    expected = [env.step(a)[0] for a in actions[60:]]

    def continued(with_supervision: bool) -> list[np.ndarray]:
        extra = {"supervision_state": supervision_state} if with_supervision else {}
        env.reset(seed=5, options={**options, "base_state": base_state, **extra})
        return [env.step(a)[0] for a in actions[60:]]

    np.testing.assert_allclose(np.array(continued(True)), np.array(expected), rtol=1e-9, atol=1e-9)
    assert np.abs(np.array(continued(False)) - np.array(expected)).max() > 1e-6


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"gate": [0.01, 0.005]}, "gate high"),
    ({"gate": [0.01]}, "gate must be"),
    ({"gate": [-1.0, 0.01]}, "gate low"),
    ({"rule": "sign-of-v"}, "rule must be one of"),
    ({"rule": "push-sign-v"}, "acts in mode"),
    ({"rule": _RULE, "base": "none", "mode": "torque", "base_state": False}, "base='none' takes neither"),
])
def test_bad_rule_or_gate_names_the_fault(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(RID, **{**_KWARGS, **kwargs})


def test_stepped_tick_by_tick_the_rule_and_the_gate_still_move_once_per_agent_period():
    """eval.floquet steps a residual environment one control tick at a time (action_repeat set to 1)
    and holds the agent's action: the plant, the rule and the gate must move as with the action
    held by the environment itself."""
    payload = {"mass": 1.5, "offset": [0, 0, 0.2]}
    held = gym.make(RID, **_KWARGS, rule=_RULE, gate=[0.005, 0.01], payload=payload, max_episode_steps=-1)
    ticked = gym.make(RID, **_KWARGS, rule=_RULE, gate=[0.005, 0.01], payload=payload, max_episode_steps=-1)
    repeat = held.unwrapped.action_repeat
    ticked.unwrapped.action_repeat = 1
    held.reset(seed=9)
    ticked.reset(seed=9)
    for action in _random_actions(held, 200):
        obs_held, *_ = held.step(action)
        for _ in range(repeat):
            obs_ticked, *_ = ticked.step(action)
        np.testing.assert_allclose(obs_ticked, obs_held, rtol=1e-12, atol=1e-12)
    assert obs_held[held.unwrapped.obs_slices["gate"]][0] == 1.0  # the check saw the gate open


def test_the_misfit_gate_reads_the_bases_adaptation():
    """gate_signal="misfit": g follows the base adaptation's misfit through the band, once armed
    (3 s); a base without an adaptation, an unknown signal, or a signal without a gate is refused."""
    env = gym.make("lc_envs/FrictionArmResidual-v0", base="friction-lc+adaptation", mode="push_target", scale=2.0,
                   rule="push_target-sign-v-integral", gate=[30.0, 100.0], gate_signal="misfit",
                   episode_seconds=5.0).unwrapped
    env.reset(seed=0)
    estimator, sup = env.base.adaptation, env.supervision
    zero = np.zeros(2, dtype=np.float32)
    for _ in range(int(supervision.MISFIT_ARMING_TIME / env.dt) - 1):
        env.step(zero)
        assert sup.gate == 0.0  # not armed yet, whatever the misfit
    env.step(zero)
    gates = []
    for ring in (0.0, 65.0, 1e4):  # the step closes a window, which replaces one entry of the ring
        estimator.fit = np.full_like(estimator.fit, ring)
        env.step(zero)
        assert sup.gate == pytest.approx(min(max((estimator.misfit - 30.0) / 70.0, 0.0), 1.0), abs=1e-12)
        gates.append(sup.gate)
    assert gates[0] == 0.0 and 0.0 < gates[1] < 1.0 and gates[2] == 1.0, gates
    for kwargs, match in (({"base": "friction-lc"}, "model adaptation"), ({"gate_signal": "energy"}, "gate_signal must"),
                          ({"gate": None}, "pass gate")):
        with pytest.raises(ValueError, match=match):
            gym.make("lc_envs/FrictionArmResidual-v0", **{"base": "friction-lc+adaptation", "mode": "push_target",
                                                          "gate": [30.0, 100.0], "gate_signal": "misfit", **kwargs})
