"""The unforced, frictionless plants conserve their physical energy at the default timestep."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest


@pytest.mark.parametrize(
    ("env_id", "kwargs", "tolerance"),
    [
        ("lc_envs/ElasticArm-v0", {}, 1e-6),
        ("lc_envs/FrictionArm-v0", {"viscous_friction": 0.0, "coulomb_friction": 0.0}, 1e-4),
    ],
    ids=["elastic", "friction"],
)
def test_energy_drift_over_ten_seconds(env_id, kwargs, tolerance):
    env = gym.make(env_id, episode_seconds=10.0, **kwargs).unwrapped
    env.reset(seed=3, options={"initial_state": "random"})
    e0 = env.physical_energy()
    # MuJoCo's own bookkeeping agrees up to the constant reference of the potential
    offset = float(env.data.energy.sum()) - e0
    zero = np.zeros(env.action_space.shape)
    ke_max = 0.0
    truncated = False
    while not truncated:
        _, _, _, truncated, info = env.step(zero)
        ke_max = max(ke_max, env.dynamics.kinetic_energy(*env.link_state()))
    assert info["truncation_reason"] == "time_limit"
    assert env.time == pytest.approx(10.0)
    assert ke_max > 0.1, "the arm must actually move"
    drift = abs(env.physical_energy() - e0) / abs(e0)
    assert drift < tolerance
    mujoco.mj_forward(env.model, env.data)  # MjData.energy is computed before each step's integration
    assert float(env.data.energy.sum()) - env.physical_energy() == pytest.approx(offset, abs=1e-9)
