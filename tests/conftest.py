"""Shared fixtures and helpers: one environment of each kind, seeded random link states,
control steps from simulated seconds. Torch runs on one thread in the tests, as lc-train
runs it: the networks are small, and on a shared machine its default threads cost far more
than they give. Hypothesis draws its examples from a fixed seed (``derandomize``): the same
examples on every run, so that a run that passes passes again."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import settings

from lc_envs import PLANT_IDS

settings.register_profile("lc-envs", derandomize=True)
settings.load_profile("lc-envs")

ENV_IDS = list(PLANT_IDS)


def pytest_configure(config):
    try:
        import torch
    except ImportError:  # a core install: no training tests
        return
    torch.set_num_threads(1)


@pytest.fixture(params=ENV_IDS, ids=["elastic", "friction"])
def env_id(request) -> str:
    return request.param


@pytest.fixture
def env(env_id):
    e = gym.make(env_id).unwrapped
    yield e
    e.close()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def random_link_states(env, rng: np.random.Generator, count: int, spread: float = 0.4):
    """(q, q̇) pairs near the task's equilibrium."""
    q0 = env.task.q_bar
    for _ in range(count):
        yield q0 + spread * rng.standard_normal(len(q0)), rng.standard_normal(len(q0))


def steps(env, seconds: float) -> int:
    """The number of control steps of ``env`` in ``seconds`` of simulated time."""
    return int(round(seconds / env.unwrapped.control_dt))
