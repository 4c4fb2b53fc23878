"""Controllers by name: ``make_controller(name, env, **overrides)``.

Defaults come from :mod:`baselines.gains` for the environment at hand; keyword overrides
replace single gains or options. Unknown names, unknown options and invalid gains raise a
clear error.
"""

from __future__ import annotations

from typing import Any

from baselines.cascaded import CascadedController
from baselines.elastic import ElasticLimitCycleController
from baselines.friction import FrictionCompensatedController
from baselines.gains import DEFAULT_GAINS
from baselines.policy import AnalyticController
from baselines.rigid import RigidLimitCycleController

__all__ = ["ADAPTATION_SUFFIX", "CONTROLLERS", "controller_names", "make_controller"]

CONTROLLERS: dict[str, type[AnalyticController]] = {
    cls.name: cls for cls in (RigidLimitCycleController, FrictionCompensatedController, ElasticLimitCycleController,
                              CascadedController)
}


def controller_names(env_id: str | None = None) -> list[str]:
    """Registered controller names (those with defaults for ``env_id`` if given)."""
    if env_id is None:
        return sorted(CONTROLLERS)
    return sorted(name for (eid, name) in DEFAULT_GAINS if eid == env_id)


#: the suffix of a controller name that switches its model adaptation on
ADAPTATION_SUFFIX = "+adaptation"


def make_controller(name: str, env, **overrides: Any) -> AnalyticController:
    """Build controller ``name`` for ``env`` with its default gains, updated by ``overrides``.

    ``"<name>+adaptation"`` is ``name`` with ``adaptation=True``: its model corrected online
    from the measured energy balance (:mod:`baselines.adaptation`).
    """
    if isinstance(name, str) and name.endswith(ADAPTATION_SUFFIX):
        if overrides.get("adaptation", True) is not True:
            raise ValueError(f"{name!r} adapts its model: adaptation={overrides['adaptation']!r} contradicts it")
        name, overrides = name[:-len(ADAPTATION_SUFFIX)], {**overrides, "adaptation": True}
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; available: {', '.join(sorted(CONTROLLERS))}")
    env_id = getattr(getattr(env, "unwrapped", None), "env_id", None)
    if env_id is None:
        raise TypeError(f"make_controller needs an lc_envs environment (gym.make('lc_envs/...')), got {env!r}")
    if (env_id, name) not in DEFAULT_GAINS:
        raise ValueError(f"controller {name!r} does not apply to {env_id}; "
                         f"available there: {', '.join(controller_names(env_id))}")
    return CONTROLLERS[name](env, **overrides)
