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

The plant-side conditions change the simulated robot through its plant options
(:attr:`lc_envs.base_env.LimitCycleEnv.plant_options`), which never reach a controller's
model: the controllers keep the description's. They lie outside the model adaptation's class
(a density scale per link) wherever a link's mass, centre of mass and inertia change out of
proportion, or where the error is not in the links at all:

- ``payload-0.5kg`` (FrictionArm): a 0.5 kg tool 10 cm beyond the hand's centre of mass;
  ``payload-1.5kg`` (ElasticArm): 1.5 kg at the tip of the last link (its mass + 30 %, the
  centre of mass 4.6 cm towards the tip); ``payload-50%`` (the robot plants): half the last
  link's mass, 5 cm from its centre of mass;
- ``com-forearm-3cm`` (FrictionArm), ``com-link3-3cm`` (ElasticArm), ``com-last-2cm`` (the
  robot plants): a link's centre of mass off by a few centimetres, its mass and central
  inertia kept;
- ``stiffness-10%`` and ``motor-inertia+20%`` (the elastic plants): the springs 10 % softer,
  the motors 20 % heavier than the description states (Paper E's controller uses both);
- ``link-friction`` (ElasticArm): viscous and Coulomb friction on the link joints
  (0.2 N m s/rad, 0.2 N m), which Paper E's model E(3) does not have;
- ``payload-...+delay+noise``: the payload together with ``delay-3`` and ``obs-noise``;
  ``payload-0.75kg+delay+noise`` (ElasticArm): half the tool of ``payload-1.5kg``, at the same
  place, with both;
  ``stiffness-10%+delay+noise`` (ElasticArm): the softer springs with both, where the drive's
  identification no longer resolves K.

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
        base or plant randomization: the condition fixes both."""
        out = {k: v for k, v in env_kwargs.items() if k not in ("base_randomization", "plant_randomization")}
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


#: the plant-side part of the combined conditions: ``delay-3`` and ``obs-noise`` together
_DELAY_NOISE = {"action_delay": 3, "obs_noise": 0.002}


def _plant_side() -> tuple[Condition, ...]:
    """The plant-side conditions (module docstring), each with its payload-and-sensing combination."""
    # (name, description, payload, whether the payload alone is a condition too)
    payloads = (
        ("payload-0.5kg", "plant: a 0.5 kg tool 10 cm beyond the hand's centre of mass, unknown to the controllers",
         {"mass": 0.5, "offset": [0.0, 0.0, -0.1]}, True),
        ("payload-1.5kg", "plant: 1.5 kg at the last link's tip (its mass + 30 %), unknown to the controllers",
         {"mass": 1.5, "offset": [0.0, 0.0, 0.2]}, True),
        ("payload-0.75kg", "plant: 0.75 kg at the last link's tip (its mass + 15 %), unknown to the controllers",
         {"mass": 0.75, "offset": [0.0, 0.0, 0.2]}, False),
        ("payload-50%", "plant: half the last link's mass 5 cm from its centre of mass, unknown to the controllers",
         {"mass_ratio": 0.5, "offset": [0.0, 0.0, 0.05]}, True),
    )
    out = []
    for name, description, payload, alone in payloads:
        if alone:
            out.append(Condition(name, description, env_kwargs={"payload": payload}))
        out.append(Condition(f"{name}+delay+noise", f"{description}; with delay-3 and obs-noise",
                             env_kwargs={"payload": payload, **_DELAY_NOISE}))
    return (
        *out,
        Condition("com-forearm-3cm", "plant: the forearm's centre of mass 3 cm further from the elbow",
                  env_kwargs={"com_offset": [[0.0, 0.0, 0.0]] * 3 + [[0.0, 0.0, -0.03]] + [[0.0, 0.0, 0.0]] * 2}),
        Condition("com-link3-3cm", "plant: the last link's centre of mass 3 cm off its axis, in the arm's plane",
                  env_kwargs={"com_offset": [0.03, 0.0, 0.0]}),
        Condition("com-last-2cm", "plant: the last link's centre of mass 2 cm off the description's",
                  env_kwargs={"com_offset": [0.02, 0.0, 0.0]}),
        Condition("stiffness-10%", "plant: springs 10 % softer than the controllers' model",
                  env_kwargs={"stiffness_scale": 0.9}),
        Condition("stiffness-10%+delay+noise", "plant: springs 10 % softer than the controllers' model; with delay-3 "
                  "and obs-noise", env_kwargs={"stiffness_scale": 0.9, **_DELAY_NOISE}),
        Condition("motor-inertia+20%", "plant: motor inertia 20 % above the controllers' model",
                  env_kwargs={"motor_inertia_scale": 1.2}),
        Condition("link-friction", "plant: link-joint friction f_v = f_c = 0.2 (Paper E's model has none)",
                  env_kwargs={"link_viscous_friction": 0.2, "link_coulomb_friction": 0.2}),
    )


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
    *_plant_side(),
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
