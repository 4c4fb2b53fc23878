"""The environment ids, defined once, and their registration with Gymnasium.

Each plant id ``lc_envs/X-v0`` has a residual-RL id ``lc_envs/XResidual-v0``: the same plant
with a residual action on top of its analytic controller (:mod:`baselines.residual`). The
residual ids are registered with a string entry point, so that importing ``lc_envs`` does
not import the controllers (the package layers: ``lc_envs`` ← ``baselines`` ← ``eval`` ←
``train``).
"""

from __future__ import annotations

import warnings

import gymnasium as gym
from gymnasium.envs.registration import register, registry

__all__ = ["ELASTIC_ARM", "FRICTION_ARM", "MAX_EPISODE_STEPS", "PLANT_IDS", "RESIDUAL_IDS", "EpisodeLengthWarning",
           "check_episode_steps", "make_env", "plant_id", "register_envs", "residual_id"]

ELASTIC_ARM = "lc_envs/ElasticArm-v0"
FRICTION_ARM = "lc_envs/FrictionArm-v0"
#: the plants, in the order tables and benchmarks list them
PLANT_IDS = (ELASTIC_ARM, FRICTION_ARM)
#: plant id -> residual id
RESIDUAL_IDS = {pid: pid.replace("-v0", "Residual-v0") for pid in PLANT_IDS}

#: ``max_episode_steps`` of every id, the steps of an episode at the default keywords: the
#: plants keep the papers' lengths (20 s and 30 s at 1 kHz); the residual ids, meant for
#: learning, default to 10 s episodes with the agent acting every 10 control ticks
MAX_EPISODE_STEPS = {ELASTIC_ARM: 20_000, FRICTION_ARM: 30_000,
                     RESIDUAL_IDS[ELASTIC_ARM]: 1_000, RESIDUAL_IDS[FRICTION_ARM]: 1_000}


class EpisodeLengthWarning(UserWarning):
    """An environment whose keywords give longer episodes than its id's ``max_episode_steps``.

    ``gym.make`` wraps every id in ``TimeLimit(max_episode_steps)``, which would end such an
    episode early: pass ``max_episode_steps`` (the new count, or -1, since the environments
    end their episodes themselves) to ``gym.make``.
    """


_ENTRY_POINTS = {
    ELASTIC_ARM: "lc_envs.elastic_arm:ElasticArmEnv",
    FRICTION_ARM: "lc_envs.friction_arm:FrictionArmEnv",
}
_RESIDUAL_ENTRY_POINT = "baselines.residual:make_residual_env"


def residual_id(env_id: str) -> str:
    """The residual id of a plant id (a residual id is returned as it is).

    Raises:
        ValueError: for an id that is neither.
    """
    if env_id in RESIDUAL_IDS.values():
        return env_id
    if env_id not in RESIDUAL_IDS:
        raise ValueError(f"no residual environment for {env_id!r}; plants: {', '.join(PLANT_IDS)}")
    return RESIDUAL_IDS[env_id]


def plant_id(env_id: str) -> str:
    """The plant id of a plant or residual id.

    Raises:
        ValueError: for an id that is neither.
    """
    for pid, rid in RESIDUAL_IDS.items():
        if env_id in (pid, rid):
            return pid
    raise ValueError(f"{env_id!r} is not an lc_envs environment; plants: {', '.join(PLANT_IDS)}, "
                     f"residual: {', '.join(RESIDUAL_IDS.values())}")


def register_envs() -> None:
    """Register every id (idempotent)."""
    for pid, entry_point in _ENTRY_POINTS.items():
        # the environments end their episodes themselves (keyword episode_seconds); the
        # TimeLimit of max_episode_steps agrees with that at the default keywords
        if pid not in registry:
            register(id=pid, entry_point=entry_point, max_episode_steps=MAX_EPISODE_STEPS[pid])
        rid = RESIDUAL_IDS[pid]
        if rid not in registry:
            register(id=rid, entry_point=_RESIDUAL_ENTRY_POINT, kwargs={"plant_id": pid},
                     max_episode_steps=MAX_EPISODE_STEPS[rid])


def check_episode_steps(env_id: str, steps: int) -> None:
    """Warn (:class:`EpisodeLengthWarning`) if ``steps`` exceeds the id's ``max_episode_steps``."""
    registered = MAX_EPISODE_STEPS[env_id]
    if steps > registered:
        warnings.warn(EpisodeLengthWarning(
            f"{env_id}: these keywords give episodes of {steps} steps, but gym.make's TimeLimit ends them after "
            f"max_episode_steps = {registered}; pass max_episode_steps={steps} (or -1) to gym.make"), stacklevel=3)


def make_env(env_id: str, **kwargs) -> gym.Env:
    """``gym.make(env_id, **kwargs)`` without Gymnasium's ``TimeLimit``: the environment ends
    its episodes itself, after ``episode_seconds`` whatever the keywords (what the harness
    and the training runs use)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EpisodeLengthWarning)
        return gym.make(env_id, max_episode_steps=-1, **kwargs)
