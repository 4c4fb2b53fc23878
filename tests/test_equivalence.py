"""The controllers compute the same laws as a straightforward evaluation of the papers'
formulas (tests/reference.py), at states along closed-loop runs from random starts."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from baselines import make_controller
from lc_envs import ELASTIC_ARM, FRICTION_ARM
from tests import reference

RTOL = 1e-9


def _close(fast, ref, what):
    fast, ref = np.asarray(fast, dtype=float), np.asarray(ref, dtype=float)
    scale = np.abs(ref).max()
    assert np.abs(fast - ref).max() <= RTOL * scale, f"{what}: {fast} vs {ref}"


def _states(env_id, controller, seed, ticks=(0, 1, 57, 300), **options):
    """(obs, controller state before the tick, the controller's torques, its state after) at some ticks."""
    env = gym.make(env_id, initial_state="random")
    ctrl = make_controller(controller, env, **options)
    obs, _ = env.reset(seed=seed)
    ctrl.reset(obs)
    for k in range(max(ticks) + 1):
        before = ctrl.state_dict()
        u = ctrl.act(obs)
        if k in ticks:
            yield ctrl, obs, before, u, ctrl.state_dict()
        obs, *_ = env.step(u)


def _parts(ctrl, obs):
    return [obs[ctrl.obs_slices[name]] for name in ctrl.plant_parts] + [float(obs[ctrl.obs_slices["H_d"]][0])]


@pytest.mark.parametrize("seed", [0, 1])
def test_rigid_lc(seed):
    for ctrl, obs, _, u, _ in _states(FRICTION_ARM, "rigid-lc", seed):
        _close(u, reference.rigid(ctrl, *_parts(ctrl, obs)), "rigid-lc torque")


@pytest.mark.parametrize("projection", [False, True])
def test_friction_lc(projection):
    for ctrl, obs, before, _, _ in _states(FRICTION_ARM, "friction-lc", 3):
        ctrl.gains = ctrl.gains.replace(projection=projection)
        ctrl.load_state_dict(before)
        u = ctrl.act(obs)
        after = ctrl.state_dict()
        tau, state = reference.friction(ctrl, *_parts(ctrl, obs), before)
        _close(u, tau, "friction-lc torque")
        for name in ("s_d", "sigma", "pi_hat"):
            _close(after[name], state[name], f"friction-lc {name}")


@pytest.mark.parametrize(("alpha", "discretization"), [(0.0, "exact"), (30.0, "exact"), (0.0, "zoh"),
                                                       (30.0, "zoh")])
def test_elastic_lc(alpha, discretization):
    for ctrl, obs, before, _, _ in _states(ELASTIC_ARM, "elastic-lc", 4, discretization=discretization):
        ctrl.gains = ctrl.gains.replace(alpha=alpha)
        ctrl.load_state_dict(before)
        u = ctrl.act(obs)
        after = ctrl.state_dict()
        tau, state = reference.elastic(ctrl, *_parts(ctrl, obs), before)
        _close(u, tau, "elastic-lc torque")
        for name in ("eta", "eta_dot", "q_bar"):
            _close(after[name], state[name], f"elastic-lc {name}")


@pytest.mark.parametrize("discretization", ["exact", "zoh"])
@pytest.mark.parametrize("feedforward", ["none", "first", "full"])
def test_cascaded(feedforward, discretization):
    for ctrl, obs, before, _, _ in _states(ELASTIC_ARM, "cascaded", 5, discretization=discretization):
        ctrl.gains = ctrl.gains.replace(feedforward=feedforward)
        ctrl.load_state_dict(before)
        _close(ctrl.act(obs), reference.cascaded(ctrl, *_parts(ctrl, obs), before), f"cascaded-{feedforward} torque")


def test_the_comparison_sees_a_different_law():
    """A law that differs only in its energy gain fails the comparison."""
    ctrl, obs, _, u, _ = next(_states(FRICTION_ARM, "rigid-lc", 0, ticks=(57,)))
    ctrl.gains = ctrl.gains.replace(K_H=ctrl.gains.K_H * (1 + 1e-6))
    with pytest.raises(AssertionError, match="rigid-lc torque"):
        _close(u, reference.rigid(ctrl, *_parts(ctrl, obs)), "rigid-lc torque")
