"""The designs compared in the ``designs-*`` scenarios, and the trained
policies they use.

A design is an analytic controller with its options (``<controller>+adaptation``: with its
model corrected online from the measured energy balance, :mod:`baselines.adaptation`), a
hand-written residual rule on a base (:data:`RULE_DESIGNS`, :mod:`baselines.rules`: the
non-learned policy of a residual mode, which a learned residual in that mode has to beat), or
a policy trained with ``lc-train`` and shipped in ``eval/policies/<name>`` (:data:`POLICIES`:
how each was trained; the command ``python benchmarks/train_designs.py`` retrains them all
from their seeds). Every design sees only what a robot's controller measures (the observation
contract of :mod:`baselines.residual`); docs/designs.md has the evidence for the forms below.

- elastic-lc+adaptation, cascaded-full+adaptation (the elastic arms): the links' parameters
  from the link-side energy balance, and with them (``identify_drive``, on by default with the
  adaptation) the springs' K and the motors' B from the motors' momentum balance
  (:mod:`baselines.drive_identification`), the errors the link-side balance cannot see.
- elastic-lc + link_target-integral + residual, mode ``link_target`` (seeds 0–2): trained on a
  family of tools behind the delay and noise of ``payload-1.5kg+delay+noise`` (0.25–2 kg at
  10–20 cm along the last link, one drawn at every reset), where the adaptation cannot resolve
  a payload's lever from a noisy balance behind the delay. A link torque of up to ±12 N m (the
  1.5 kg tool's gravity torque reaches 11 N m over the motion) and a shift of the energy
  target, weighed against the rule of the mode by a gate on the base's filtered constraint error
  (:mod:`baselines.supervision`): where elastic-lc holds its model's submanifold (the nominal
  plant) the design is the rule, where the plant leaves it off (3.7 cm) the agent acts; the
  gate is armed 1.5 s after a reset, past the start's transient. Trained on one tool (1.5 kg),
  it lost to its base with half of it on one seed of three; under softer springs behind the
  delay and noise (:data:`ELASTIC_STIFFNESS_TRIED`) it was worse than its base.
  A residual on the adapting base under the model-side errors (:data:`ELASTIC_RESIDUAL_TRIED`)
  was worse than the base at every periodic evaluation: there the adaptation leaves errors at
  the level of the exact model (docs/designs.md).
- friction-lc+adaptation + push_target-sign-v-integral + residual, mode ``push_target``, payload
  (seeds 0–2): trained on the plant of ``payload-0.5kg``, where the adaptation's bounded
  candidate stalls the arm. The push and a shift of the energy target, weighed against the rule
  of the mode by a gate on the misfit of the base's adaptation (``gate_signal="misfit"``,
  :mod:`baselines.supervision`): FrictionArm's constraint error does not separate the tool from
  the nominal plant, the adaptation's test of fit does; where its class explains the measured
  balance (the nominal plant, its model errors) the design is the rule. Without the gate the
  same training was level with the rule under the tool and 15× above it on the nominal plant;
  with a motor torque besides (mode ``push_torque_target``, :data:`FRICTION_TORQUE_TRIED`) it
  brought the energy error below the rule's by leaving the submanifold (docs/designs.md).
- friction-lc+adaptation + residual, mode ``push``: the base corrects its own model; what no
  model correction can do is restart an arm that friction has stopped below H_d (its
  pumping torque is ∝ v, and at rest the energy balance says nothing). The residual's force
  along the nullspace direction acts only while the base's model measures an energy deficit
  of more than 10 %, and cannot touch the constraint.
- rigid-lc + residual, mode ``nullspace``: rigid-lc's shortfall is friction it does not
  compensate, which drains energy along the orbit; a generalized force along the nullspace
  direction puts energy back without touching the constraint.
- observation: the measured plant state, H_d, the task features (H̃, x, ẋ, v) and the base's
  energy error computed from it with the base's model, and the base's dynamic state.
- rewards (from the plant's exact energy, which the policy never sees): friction-lc's
  residual the Cauchy loss of the energy error, which near the cycle is the quadratic and
  beyond σ logarithmic, so that the random start's transient does not swamp the reward of
  the last millijoules; rigid-lc's residual quadratic.
- training: domain randomization over the base's model masses (uniform, a little wider than
  the conditions evaluated), or one plant-side condition's plant (:attr:`PolicySpec.condition`:
  the policy of one robot as it is, with its tool), seeded random starts, 10 s episodes, the
  agent at 100 Hz; the shipped model is the best periodic evaluation (seeds 10000+, never
  those of the scenarios), on the plant it is trained on: by orbit error, or by return where
  the orbit error does not follow the energy (``select``, the ElasticArm payload residuals).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from baselines.conditions import get_condition
from lc_envs.plants import ARM, ELASTIC_ARM, ELASTIC_JOINT_ARM, FRICTION_ARM
from lc_envs.registration import residual_id

__all__ = ["ANALYTIC_DESIGNS", "ELASTIC_RESIDUAL_TRIED", "ELASTIC_STIFFNESS_TRIED", "LEARNED_DESIGNS", "POLICIES",
           "POLICY_DIR", "RULE_DESIGNS", "SEEDS", "PolicySpec"]

#: the shipped policies (package data: there in a source checkout and in an installed wheel alike)
POLICY_DIR = Path(__file__).resolve().parent / "policies"


@dataclass(frozen=True)
class PolicySpec:
    """How a shipped policy is trained: ``lc-train --env ENV --algo ALGO --timesteps T --seed S
    --env-kwargs ENV_KWARGS --hyperparams HYPERPARAMS [--condition CONDITION]``.

    Attributes:
        env_id: the residual environment id it is trained on.
        env_kwargs: its keywords (plant, base, residual mode and scale, randomization), before
            the condition.
        timesteps: agent steps of training.
        seed: the training run's seed.
        algo: SB3 algorithm.
        hyperparams: SB3 arguments and lc-train's run keys.
        condition: the condition whose plant it is trained on (:mod:`baselines.conditions`;
            None: the nominal plant). A plant-side condition is the robot as it is, a tool
            mounted, which the controllers' models do not have; the reward (the plant's exact
            energy, never observed) is what carries that plant into the policy.
        training_plant: plant keywords of its training beyond the condition: the sensing it is
            trained behind (``action_delay``, ``obs_noise``) and a ``plant_randomization`` over a
            family of plants. They are not part of the design: the scenarios run it on the plant of
            each of their conditions, the nominal plant included. With a condition, they must not
            fix what it fixes (lc-train applies the condition after them and drops a randomization).
    """

    env_id: str
    env_kwargs: dict[str, Any]
    timesteps: int
    seed: int = 0
    algo: str = "sac"
    hyperparams: dict[str, Any] = field(default_factory=dict)
    condition: str | None = None
    training_plant: dict[str, Any] = field(default_factory=dict)

    @property
    def base(self) -> str:
        return self.env_kwargs["base"]

    @property
    def trained_env_kwargs(self) -> dict[str, Any]:
        """The keywords of the environment it is trained on: ``env_kwargs`` with ``training_plant``,
        under its condition."""
        kwargs = {**self.env_kwargs, **self.training_plant}
        if self.condition is None:
            return kwargs
        return get_condition(self.condition).residual_env_kwargs(kwargs)


#: TD3 with small networks (the shipped files stay small), observation normalization, Gaussian
#: exploration noise of 0.1 (a residual explores near zero), an evaluation every 5,000 steps
_TD3 = {"learning_rate": 3e-4, "buffer_size": 100_000, "learning_starts": 2_000, "batch_size": 256, "gamma": 0.99,
        "policy_kwargs": {"net_arch": [64, 64]}, "normalize": True, "action_noise": 0.1, "eval_freq": 5_000,
        "eval_episodes": 3}
_TIMESTEPS = 60_000
#: rewards that weigh the errors a residual should remove: the base's typical error ~ 1 per tick
_ELASTIC_REWARD = {"energy_weight": 16.0, "constraint_weight": 2500.0}
_FRICTION_REWARD = {"energy_weight": 400.0, "effort_weight": 1e-5}
#: a Cauchy loss of the energy error (σ = 5 mJ): near the cycle as the quadratic with weight
#: 4e4, beyond σ logarithmic, so that the random start's transient does not swamp the reward
#: of the last millijoules (docs/designs.md compares the two rewards)
_FRICTION_PRECISION_REWARD = {"energy_weight": 4e4, "energy_reward_scale": 0.005, "effort_weight": 1e-5}
#: friction-lc correcting its own model, with a nullspace force (±2 N m) below 0.9 H_d that can
#: restart a stalled arm
_FRICTION_RESIDUAL = {"mode": "push", "scale": 2.0, "base_state": True,
                      "base_randomization": {"model_mass_scale": [0.95, 1.25]}, **_FRICTION_PRECISION_REWARD}

#: tried and not shipped (docs/designs.md): elastic-lc+adaptation with a torque of ±1 N m added
#: to its desired link torque; every periodic evaluation was far worse than the base alone
ELASTIC_RESIDUAL_TRIED = {"base": "elastic-lc+adaptation", "mode": "link", "scale": 1.0, "base_state": True,
                          "base_randomization": {"model_mass_scale": [0.85, 1.15]}, **_ELASTIC_REWARD}

#: friction-lc+adaptation with a gated push and a shift of its energy target (mode ``push_target``),
#: trained on the plant with the tool of ``payload-0.5kg``: what the controllers' models lack,
#: the policy learns from the reward on that plant; weighed against the rule of its mode by a gate
#: on the misfit of the base's adaptation, which from 3 s on stays below 17 wherever its class
#: holds the plant and with the tool is 37-4.7e5 from 5 s on (baselines.adaptation)
_PAYLOAD_RESIDUAL = {"base": "friction-lc+adaptation", "mode": "push_target", "scale": 2.0, "base_state": True,
                     **_FRICTION_PRECISION_REWARD, "rule": "push_target-sign-v-integral", "gate": [30.0, 100.0],
                     "gate_signal": "misfit"}
#: tried and not shipped (docs/designs.md): the same with a motor torque of up to ±2 N m per joint
#: besides (mode ``push_torque_target``), seed 0; its energy error fell below the rule's with the
#: arm 0.03 rad off its submanifold, and with the constraint in the reward (weight 1e4, 4e4) it did
#: not learn within the budget
FRICTION_TORQUE_TRIED = {**_PAYLOAD_RESIDUAL, "mode": "push_torque_target"}
#: elastic-lc with a link torque of up to ±12 N m on its desired link torque and a shift of its
#: energy target (mode ``link_target``), trained on the plant of ``payload-1.5kg+delay+noise``: the
#: payload's gravity torque, up to 11 N m over the motion, which the adaptation cannot resolve
#: from a noisy balance behind the delay
_ELASTIC_PAYLOAD_RESIDUAL = {"base": "elastic-lc", "mode": "link_target", "scale": 12.0, "base_state": True,
                             "energy_weight": 2500.0, "energy_reward_scale": 0.02, "constraint_weight": 2500.0}
#: the same residual weighed against the rule of its mode by a gate on the base's filtered
#: constraint error (baselines.supervision): the rule alone where elastic-lc holds its model's
#: submanifold (the nominal plant, x -> 6e-7), the agent alone where the tool leaves it 3.7 cm off
_ELASTIC_SUPERVISED_RESIDUAL = {**_ELASTIC_PAYLOAD_RESIDUAL, "rule": "link_target-integral", "gate": [0.005, 0.01]}
#: tried and not shipped (docs/designs.md): the same design trained under softer springs behind
#: the delay and noise (stiffness-10%+delay+noise, seed 0), where every analytic design stays 9-10 %
#: of H_d off; its periodic evaluations were 0.18-9.5 J, where the base alone is at 0.09 J
ELASTIC_STIFFNESS_TRIED = (_ELASTIC_SUPERVISED_RESIDUAL, "stiffness-10%+delay+noise")
#: the tools ElasticArm's payload residuals are trained on, one drawn at every reset: 0.25-2 kg
#: on the last link's axis, 10-20 cm from its joint (the tip), behind the delay and noise of
#: payload-1.5kg+delay+noise. One policy per tool (trained on payload-1.5kg+delay+noise alone)
#: won there and lost to its base with half the tool on one seed of three (0.78 J against 0.54,
#: docs/designs.md): a robot's tool is not known to the kilogram
_ELASTIC_PAYLOAD_FAMILY = {**get_condition("delay-3").env_kwargs, **get_condition("obs-noise").env_kwargs,
                           "plant_randomization": {"payload_mass": [0.25, 2.0],
                                                   "payload_offset": [[0.0, 0.0, 0.1], [0.0, 0.0, 0.2]]}}
#: where the payload residuals run: the nominal plant (the tool taken off) and tools they are
#: trained on (ElasticArm: two of the family, with the delay and noise; FrictionArm: its tool, and
#: with delay and noise besides). ElasticArm's payload alone is left out: there the adaptation
#: ends at the exact model's precision (5e-5 J), which a policy trained behind a delay cannot
#: approach, and designs-elastic has no time for it within 20 minutes
_ELASTIC_PAYLOAD_CONDITIONS = ("nominal", "payload-1.5kg+delay+noise", "payload-0.75kg+delay+noise")
#: the rule of the elastic residuals' mode on their base, wherever one of them runs
_ELASTIC_RULE_CONDITIONS = (*_ELASTIC_PAYLOAD_CONDITIONS, "stiffness-10%+delay+noise")
_FRICTION_PAYLOAD_CONDITIONS = ("nominal", "payload-0.5kg", "payload-0.5kg+delay+noise")
#: the training seeds of a design shipped over several (its table rows: each seed and their mean)
SEEDS = (0, 1, 2)

POLICIES: dict[str, PolicySpec] = {
    "friction-lc-residual": PolicySpec(residual_id(FRICTION_ARM), {"base": "friction-lc+adaptation",
                                                                   **_FRICTION_RESIDUAL},
                                       _TIMESTEPS, algo="td3", hyperparams=_TD3),
    "rigid-lc-residual": PolicySpec(residual_id(FRICTION_ARM), {"base": "rigid-lc", "mode": "nullspace", "scale": 2.0,
                                                                **_FRICTION_REWARD},
                                    _TIMESTEPS, algo="td3", hyperparams=_TD3),
    **{f"friction-lc-rule-residual-payload-s{seed}": PolicySpec(residual_id(FRICTION_ARM), _PAYLOAD_RESIDUAL,
                                                               _TIMESTEPS, seed=seed, algo="td3",
                                                               hyperparams={**_TD3, "eval_episodes": 4},
                                                               condition="payload-0.5kg")
       for seed in SEEDS},
    # the best model by the evaluation's return: under the payload the link torque leaves the
    # orbit 0.1 rad off whatever the energy, and the orbit error chose checkpoints 4-41x off in
    # energy (docs/designs.md); eight evaluation starts (eight tools), for a choice less of luck
    **{f"elastic-lc-rule-residual-payloads-dn-s{seed}": PolicySpec(residual_id(ELASTIC_ARM),
                                                                  _ELASTIC_SUPERVISED_RESIDUAL, _TIMESTEPS, seed=seed,
                                                                  algo="td3",
                                                                  hyperparams={**_TD3, "eval_episodes": 8,
                                                                               "select": "mean_reward"},
                                                                  training_plant=_ELASTIC_PAYLOAD_FAMILY)
       for seed in SEEDS},
}

#: per arm, the hand-written residual rules (baselines.rules), each in the residual environment of
#: its mode: (design, rule, residual id, its keywords, the conditions it runs under: None for every
#: one); the base of a learned design in the same mode, or the arm's best analytic base where none
#: is shipped, under the conditions that design runs
RULE_DESIGNS: dict[str, tuple[tuple[str, str, str, dict[str, Any], tuple[str, ...] | None], ...]] = {
    ELASTIC_ARM: (("elastic-lc+adaptation+link_target-integral", "link_target-integral", residual_id(ELASTIC_ARM),
                   {"base": "elastic-lc+adaptation", "mode": "link_target"}, None),
                  ("elastic-lc+link_target-integral", "link_target-integral", residual_id(ELASTIC_ARM),
                   {"base": "elastic-lc", "mode": "link_target"}, _ELASTIC_RULE_CONDITIONS)),
    FRICTION_ARM: (("friction-lc+adaptation+push-sign-v", "push-sign-v", residual_id(FRICTION_ARM),
                    {"base": "friction-lc+adaptation", "mode": "push", "scale": 2.0}, None),
                   ("friction-lc+adaptation+push_target-sign-v-integral", "push_target-sign-v-integral",
                    residual_id(FRICTION_ARM), {"base": "friction-lc+adaptation", "mode": "push_target", "scale": 2.0},
                    None)),
    ARM: (("friction-lc+adaptation+push-sign-v", "push-sign-v", residual_id(ARM),
           {"base": "friction-lc+adaptation", "mode": "push"}, None),),
    ELASTIC_JOINT_ARM: (("elastic-lc+adaptation+link_target-integral", "link_target-integral",
                         residual_id(ELASTIC_JOINT_ARM), {"base": "elastic-lc+adaptation", "mode": "link_target"},
                         None),),
}

#: where ElasticArm's cascade without feedforward runs: the nominal plant and the sensing
#: conditions. It misses the cycle on the nominal plant (0.66 J: Paper E's case for the
#: feedforward) and did under every model- and plant-side condition (0.30-2.96 J, docs/designs.md);
#: its 40 episodes under the plant-side conditions would take designs-elastic to 19-20 minutes
_CASCADE_NONE_CONDITIONS = ("nominal", "delay-3", "obs-noise")

#: per arm, the analytic designs: (design, controller, options, the conditions it runs under:
#: None for every one)
ANALYTIC_DESIGNS: dict[str, tuple[tuple[str, str, dict[str, Any], tuple[str, ...] | None], ...]] = {
    ELASTIC_ARM: (("elastic-lc", "elastic-lc", {}, None),
                  ("cascaded-none", "cascaded", {"feedforward": "none"}, _CASCADE_NONE_CONDITIONS),
                  ("cascaded-full", "cascaded", {"feedforward": "full"}, None),
                  ("elastic-lc+adaptation", "elastic-lc+adaptation", {}, None),
                  ("cascaded-full+adaptation", "cascaded+adaptation", {"feedforward": "full"}, None)),
    FRICTION_ARM: (("friction-lc", "friction-lc", {}, None), ("rigid-lc", "rigid-lc", {}, None),
                   ("friction-lc+adaptation", "friction-lc+adaptation", {}, None)),
    ARM: (("friction-lc", "friction-lc", {}, None), ("friction-lc+adaptation", "friction-lc+adaptation", {}, None)),
    ELASTIC_JOINT_ARM: (("elastic-lc", "elastic-lc", {}, None),
                        ("cascaded-none", "cascaded", {"feedforward": "none"}, None),
                        ("elastic-lc+adaptation", "elastic-lc+adaptation", {}, None)),
}
#: per arm, the learned designs: (design, shipped policy, the conditions it runs under: None for
#: every one); a design over several training seeds is one design per seed, ``<name>-s<seed>``
#: (:data:`eval.design_tables.SEED_SUFFIX`), whose tables add their mean
LEARNED_DESIGNS: dict[str, tuple[tuple[str, str, tuple[str, ...] | None], ...]] = {
    ELASTIC_ARM: tuple((f"elastic-lc+link_target-integral+residual-payloads-dn-s{seed}",
                        f"elastic-lc-rule-residual-payloads-dn-s{seed}", _ELASTIC_PAYLOAD_CONDITIONS)
                       for seed in SEEDS),
    FRICTION_ARM: (("friction-lc+adaptation+residual", "friction-lc-residual", None),
                   ("rigid-lc+residual", "rigid-lc-residual", None),
                   # trained on the payload's plant: there, with delay and noise besides, and with
                   # the tool taken off (the nominal plant)
                   *((f"friction-lc+adaptation+push_target-sign-v-integral+residual-payload-s{seed}",
                      f"friction-lc-rule-residual-payload-s{seed}", _FRICTION_PAYLOAD_CONDITIONS) for seed in SEEDS)),
    ARM: (),
    ELASTIC_JOINT_ARM: (),
}
