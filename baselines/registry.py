"""Controllers by name: ``make_controller(name, env, **overrides)``.

Defaults come from the plant's declaration (:mod:`lc_envs.plants`); keyword overrides
replace single gains or options. Unknown names, unknown options and invalid gains raise a
clear error.
"""

from __future__ import annotations

from typing import Any

from baselines.cascaded import CascadedController
from baselines.elastic import ElasticLimitCycleController
from baselines.friction import FrictionCompensatedController
from baselines.policy import AnalyticController
from baselines.rigid import RigidLimitCycleController
from lc_envs.registration import PLANTS, plant_id, plant_of

__all__ = ["ADAPTATION_SUFFIX", "CONTROLLERS", "controller_names", "make_controller"]

CONTROLLERS: dict[str, type[AnalyticController]] = {
    cls.name: cls for cls in (RigidLimitCycleController, FrictionCompensatedController, ElasticLimitCycleController,
                              CascadedController)
}


def controller_names(env_id: str | None = None) -> list[str]:
    """Registered controller names (those with defaults for ``env_id`` if given)."""
    if env_id is None:
        return sorted(CONTROLLERS)
    return sorted(name for name in PLANTS[plant_id(env_id)].controllers if name in CONTROLLERS)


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
    plant = plant_of(env)
    if name not in plant.controllers:
        raise ValueError(f"controller {name!r} does not apply to {plant.id}; "
                         f"available there: {', '.join(controller_names(plant.id))}")
    return CONTROLLERS[name](env, **overrides)
