"""The environment ids, defined once, and their registration with Gymnasium.

Each plant id ``lc_envs/X-v0`` has a residual-RL id ``lc_envs/XResidual-v0``: the same plant
with a residual action on top of its analytic controller (:mod:`baselines.residual`). The
residual ids are registered with a string entry point, so that importing ``lc_envs`` does
not import the controllers (the package layers: ``lc_envs`` ← ``baselines`` ← ``eval`` ←
``train``).
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

__all__ = ["ELASTIC_ARM", "FRICTION_ARM", "PLANT_IDS", "RESIDUAL_IDS", "plant_id", "register_envs", "residual_id"]

ELASTIC_ARM = "lc_envs/ElasticArm-v0"
FRICTION_ARM = "lc_envs/FrictionArm-v0"
#: the plants, in the order tables and benchmarks list them
PLANT_IDS = (ELASTIC_ARM, FRICTION_ARM)
#: plant id -> residual id
RESIDUAL_IDS = {pid: pid.replace("-v0", "Residual-v0") for pid in PLANT_IDS}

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
        if pid not in registry:
            # the environments end their episodes themselves (keyword episode_seconds)
            register(id=pid, entry_point=entry_point)
        rid = RESIDUAL_IDS[pid]
        if rid not in registry:
            register(id=rid, entry_point=_RESIDUAL_ENTRY_POINT, kwargs={"plant_id": pid})
