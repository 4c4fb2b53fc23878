"""Imperfection conditions: named sets of plant and controller options under which the designs
are compared (``lc-eval --condition``, ``lc-train --condition``, the ``designs-*`` scenarios).

Each condition is a change from the nominal set-up; a plant's declaration names the conditions
it is compared under (:attr:`lc_envs.registration.Plant.conditions`). The shipped ones:

- ``nominal``: the plant and the controllers' models as shipped;
- ``model-mass-10%``, ``model-mass+10%`` (ElasticArm), ``model-mass+20%`` (FrictionArm):
  every link mass and inertia of the controller's model scaled by 0.9, 1.1 or 1.2, the
  plant nominal (a residual's base gets the same model);
- ``model-mass+25%`` (ElasticArm), ``model-mass+35%`` (FrictionArm): the same at 1.25 and
  1.35, beyond the range the residuals were trained on;
- ``model-payload`` (ElasticArm), ``model-forearm-30%`` (FrictionArm): errors that are not a
  common scale, a load the model lacks: the model's last link × 0.77 on ElasticArm (the
  plant's is 30 % heavier), the last three links × 0.7 on FrictionArm;
- ``delay-3``: the motors apply the command of three control periods earlier (3 ms);
- ``obs-noise``: Gaussian noise of standard deviation 0.002 (rad, rad/s) on every measured
  joint angle and velocity;
- ``friction-x2`` (FrictionArm): plant friction twice the default (f_v = f_c = 0.5 on every
  joint), which no controller is told; the adaptive law has to learn it;
- ``low-energy`` (FrictionArm): H_d = 0.05 J, a quarter of the default, where the arm moves
  slowly and sticks often, so the adaptive law can stall before it has learned.

A condition's controller options go to the analytic controller of a case, or to the base of
a residual policy (``base_kwargs``); its plant options go to the environment.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from lc_envs.registration import PLANTS, plant_id

__all__ = ["CONDITIONS", "Condition", "conditions_for", "get_condition"]


@dataclass(frozen=True)
class Condition:
    """A named imperfection.

    Attributes:
        name: the condition's name (the ``condition`` field of the episode records).
        description: one line for tables and ``--help``.
        env_kwargs: plant keywords.
        controller_kwargs: options of the analytic controller (or of a residual's base).
    """

    name: str
    description: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    controller_kwargs: dict[str, Any] = field(default_factory=dict)

    def residual_env_kwargs(self, env_kwargs: dict[str, Any]) -> dict[str, Any]:
        """A residual environment's keywords under this condition: the plant keywords updated,
        the base's options updated (none for a run from scratch, which has no model), and no
        base randomization: the condition fixes the base."""
        out = {k: v for k, v in env_kwargs.items() if k != "base_randomization"}
        out.update(self.env_kwargs)
        if self.controller_kwargs and out.get("base") != "none":
            out["base_kwargs"] = {**out.get("base_kwargs", {}), **self.controller_kwargs}
        return out

    def check_plant(self, env_id: str) -> None:
        """Raise ValueError if ``env_id``'s plant is not declared with this condition."""
        plant = PLANTS[plant_id(env_id)]
        if self.name not in plant.conditions:
            plants = [pid for pid, p in PLANTS.items() if self.name in p.conditions]
            raise ValueError(f"condition {self.name!r} applies to {', '.join(plants) or 'no declared plant'}, not to "
                             f"{env_id} (its conditions: {', '.join(plant.conditions)})")


CONDITIONS: dict[str, Condition] = {c.name: c for c in (
    Condition("nominal", "the plant and the controllers' models as shipped"),
    Condition("model-mass-10%", "controller model: link masses and inertias x 0.9",
              controller_kwargs={"model_mass_scale": 0.9}),
    Condition("model-mass+10%", "controller model: link masses and inertias x 1.1",
              controller_kwargs={"model_mass_scale": 1.1}),
    Condition("model-mass+20%", "controller model: link masses and inertias x 1.2",
              controller_kwargs={"model_mass_scale": 1.2}),
    Condition("model-mass+25%", "controller model: link masses and inertias x 1.25 (beyond the training range)",
              controller_kwargs={"model_mass_scale": 1.25}),
    Condition("model-payload", "controller model: the last link's mass and inertia x 0.77 (a payload it lacks)",
              controller_kwargs={"model_mass_scale": [1.0, 1.0, 0.77]}),
    Condition("model-mass+35%", "controller model: link masses and inertias x 1.35 (beyond the training range)",
              controller_kwargs={"model_mass_scale": 1.35}),
    Condition("model-forearm-30%", "controller model: the last three links' masses and inertias x 0.7 (a payload it lacks)",
              controller_kwargs={"model_mass_scale": [1.0, 1.0, 1.0, 0.7, 0.7, 0.7]}),
    Condition("delay-3", "actuation delay of 3 control periods (3 ms)",
              env_kwargs={"action_delay": 3}),
    Condition("obs-noise", "measurement noise, std 0.002 rad and rad/s",
              env_kwargs={"obs_noise": 0.002}),
    Condition("friction-x2", "plant friction f_v = f_c = 0.5 (twice the default), unknown to the controllers",
              env_kwargs={"viscous_friction": 0.5, "coulomb_friction": 0.5}),
    Condition("low-energy", "H_d = 0.05 J (a quarter of the default): slow motion, frequent sticking",
              env_kwargs={"H_d": 0.05}),
)}


def get_condition(name: str) -> Condition:
    """The condition of a name.

    Raises:
        ValueError: for an unknown name (the message lists the known ones).
    """
    if not isinstance(name, str) or name not in CONDITIONS:
        raise ValueError(f"unknown condition {name!r}; known: {', '.join(CONDITIONS)}")
    return CONDITIONS[name]


def conditions_for(env_id: str) -> tuple[Condition, ...]:
    """The conditions ``env_id``'s plant is declared with, in the declaration's order (nominal first)."""
    return tuple(get_condition(name) for name in PLANTS[plant_id(env_id)].conditions)
