"""The designs compared in ``designs-elastic`` and ``designs-friction``, and the trained
policies they use.

A design is an analytic controller with its options, or a policy trained with ``lc-train``
and shipped in ``policies/<name>`` (:data:`POLICIES`: how each was trained; the command
``python benchmarks/train_designs.py`` retrains them all from their seeds).

Why the residuals look as they do (docs/designs.md has the evidence):

- residuals on a base with a mass error correct the base's model: a uniform error in the link
  masses and inertias is an error in every model-dependent term of the base at once: its
  gravity and inertia terms (which offset the constraint) and the energy it regulates (its
  model's, not the plant's). Exact corrections computed from the true model show both
  matter: a gravity correction alone cuts the energy error of elastic-lc under ±10 % mass
  error only 2.8×, a shifted energy target alone does not help friction-lc at all, the exact
  model does everything. A nullspace-only residual could not remove the constraint offset at
  all; a torque residual in the 3-5 N m range of the exact corrections learned worse than the
  base in pilot runs (link and target modes, SAC and TD3, 100,000 steps).
- ElasticArm residuals, mode ``model_adaptive``: the correction w follows the normalized
  descent of ½ (H_w − H)² and the agent sets the law's gain (0 to 2 γ, γ = 5/s). An earlier
  residual that set w's rate freely (mode ``model``, 0.25/s) learned an adaptation law of its
  own, but without its guarantees: under the exact model it held w off 0 (43× the base's
  energy error), and from one start of ten under −10 % it drove w to its bound. The law's
  descent keeps w at 0 where the model is right, whatever the agent does, and shrinks
  |w − w*| at every tick where the energy is linear in w (tests
  ``test_model_adaptive_residual_is_the_base_whatever_it_does_where_the_model_is_right``,
  ``test_model_adaptive_law_shrinks_the_model_error_at_every_tick``). The same law with the
  gain fixed (a ≡ 0) is evaluated as an analytic design of its own (:data:`ADAPTIVE_DESIGNS`),
  so the tables show what the learned gain adds. model_scale 0.15 covers the masses
  evaluated (0.9-1.1, training ±12 %).
- friction-lc + residual, mode ``model_adaptive_nullspace``: the model correction as above
  (model_scale 0.2 covers the +20 % evaluated), and a force along the nullspace direction
  that acts only below 0.9 H_d. friction-lc stalls from some starts (the arm stops below
  H_d before π̂ has learned the friction, and its pumping torque is proportional to v): at
  rest there is no energy signal for the law and no torque along the orbit, so the model
  correction alone cannot restart the arm (test ``test_model_nullspace_residual_restarts_an_arm_at_rest``);
  the nullspace force can, without touching the constraint. On the cycle it is gated off:
  the previous residual (mode ``model_nullspace``, a free rate of w) drifted w and kept a
  steady force on the nominal plant, 6-16× worse than friction-lc where it does not stall,
  and with the law under it and a dead zone of 0.1 in a instead of the gate the policy still
  pushed on the cycle, 2.7-5.8× worse.
- rigid-lc + residual, mode ``nullspace``: rigid-lc's shortfall is friction it does not
  compensate, which drains energy along the orbit; a generalized force along the nullspace
  direction puts energy back without touching the constraint.
- observation: the plant state, H_d, the task features (H̃, x, ẋ, v), the base's own energy
  error H̃_base, the model correction w with the corrected model's energy error on the plant
  state, its slope in w and their product (the gradient of ½ (H_w − H)² in w), and the
  base's dynamic state (η, η̇, q̄ of elastic-lc; s_d, σ, π̂ of friction-lc).
- rewards: quadratic in the errors on ElasticArm; the Cauchy loss of the energy error for
  friction-lc's residual, which near the cycle is the quadratic and beyond σ logarithmic, so
  that the random start's transient does not swamp the reward of the last millijoules.
- training: domain randomization over the base's model masses (uniform, a little wider than
  the conditions evaluated), seeded random starts, 10 s episodes, the agent at 100 Hz; the
  shipped model is the best periodic evaluation (seeds 10000+, never those of the scenarios).
- from scratch: the same budget and algorithm, torque mode, the full motor torque range.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lc_envs.registration import ELASTIC_ARM, FRICTION_ARM, residual_id

__all__ = ["ADAPTIVE_DESIGNS", "ANALYTIC_DESIGNS", "LEARNED_DESIGNS", "POLICIES", "POLICY_DIR", "PolicySpec"]

#: the shipped policies (a source checkout's ``policies/`` folder)
POLICY_DIR = Path(__file__).resolve().parents[1] / "policies"


@dataclass(frozen=True)
class PolicySpec:
    """How a shipped policy is trained: ``lc-train --env ENV --algo ALGO --timesteps T --seed S
    --env-kwargs ENV_KWARGS --hyperparams HYPERPARAMS``.

    Attributes:
        env_id: the residual environment id it is trained on.
        env_kwargs: its keywords (plant, base, residual mode and scale, randomization).
        timesteps: agent steps of training.
        seed: the training run's seed.
        algo: SB3 algorithm.
        hyperparams: SB3 arguments and lc-train's run keys.
    """

    env_id: str
    env_kwargs: dict[str, Any]
    timesteps: int
    seed: int = 0
    algo: str = "sac"
    hyperparams: dict[str, Any] = field(default_factory=dict)

    @property
    def base(self) -> str:
        return self.env_kwargs["base"]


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
#: of the last millijoules (with the quadratic reward the periodic evaluations of the same
#: training were 0.019-0.07 J, with this loss 0.006-0.009 J)
_FRICTION_PRECISION_REWARD = {"energy_weight": 4e4, "energy_reward_scale": 0.005, "effort_weight": 1e-5}
#: the model correction by the adaptation law, the agent setting its gain (a = 0: gain 5/s)
_ELASTIC_ADAPTATION = {"mode": "model_adaptive", "model_scale": 0.15, "model_gain": 5.0}
_ELASTIC_RESIDUAL = {**_ELASTIC_ADAPTATION, "base_state": True,
                     "base_randomization": {"model_mass_scale": [0.88, 1.12]}, **_ELASTIC_REWARD}
#: the same law, and a nullspace force (±2 N m, below 0.9 H_d) that can restart a stalled arm
_FRICTION_ADAPTATION = {"mode": "model_adaptive_nullspace", "scale": 2.0, "model_scale": 0.2, "model_gain": 5.0}
_FRICTION_RESIDUAL = {**_FRICTION_ADAPTATION, "base_state": True,
                      "base_randomization": {"model_mass_scale": [0.95, 1.25]}, **_FRICTION_PRECISION_REWARD}

POLICIES: dict[str, PolicySpec] = {
    "elastic-lc-residual": PolicySpec(residual_id(ELASTIC_ARM), {"base": "elastic-lc", **_ELASTIC_RESIDUAL},
                                      _TIMESTEPS, algo="td3", hyperparams=_TD3),
    "cascaded-residual": PolicySpec(residual_id(ELASTIC_ARM),
                                    {"base": "cascaded", "base_kwargs": {"feedforward": "full"}, **_ELASTIC_RESIDUAL},
                                    _TIMESTEPS, algo="td3", hyperparams=_TD3),
    "elastic-scratch": PolicySpec(residual_id(ELASTIC_ARM), {"base": "none", "mode": "torque", **_ELASTIC_REWARD},
                                  _TIMESTEPS, algo="td3", hyperparams=_TD3),
    "friction-lc-residual": PolicySpec(residual_id(FRICTION_ARM), {"base": "friction-lc", **_FRICTION_RESIDUAL},
                                       _TIMESTEPS, algo="td3", hyperparams=_TD3),
    "rigid-lc-residual": PolicySpec(residual_id(FRICTION_ARM), {"base": "rigid-lc", "mode": "nullspace", "scale": 2.0,
                                                                **_FRICTION_REWARD},
                                    _TIMESTEPS, algo="td3", hyperparams=_TD3),
    "friction-scratch": PolicySpec(residual_id(FRICTION_ARM), {"base": "none", "mode": "torque", **_FRICTION_REWARD},
                                   _TIMESTEPS, algo="td3", hyperparams=_TD3),
}

#: per arm, the analytic designs: (design, controller, options)
ANALYTIC_DESIGNS: dict[str, tuple[tuple[str, str, dict[str, Any]], ...]] = {
    ELASTIC_ARM: (("elastic-lc", "elastic-lc", {}), ("cascaded-none", "cascaded", {"feedforward": "none"}),
                  ("cascaded-full", "cascaded", {"feedforward": "full"})),
    FRICTION_ARM: (("friction-lc", "friction-lc", {}), ("rigid-lc", "rigid-lc", {})),
}
#: per arm, the analytic adaptive designs: (design, keywords of the residual environment),
#: evaluated with the residual a ≡ 0 (the adaptive modes: the adaptation law at its gain γ,
#: no force, nothing learned)
ADAPTIVE_DESIGNS: dict[str, tuple[tuple[str, dict[str, Any]], ...]] = {
    ELASTIC_ARM: (("elastic-lc+adaptation", {"base": "elastic-lc", **_ELASTIC_ADAPTATION}),
                  ("cascaded-full+adaptation",
                   {"base": "cascaded", "base_kwargs": {"feedforward": "full"}, **_ELASTIC_ADAPTATION})),
    FRICTION_ARM: (("friction-lc+adaptation", {"base": "friction-lc", **_FRICTION_ADAPTATION}),),
}
#: per arm, the learned designs: (design, shipped policy)
LEARNED_DESIGNS: dict[str, tuple[tuple[str, str], ...]] = {
    ELASTIC_ARM: (("elastic-lc+residual", "elastic-lc-residual"), ("cascaded-full+residual", "cascaded-residual"),
                  ("scratch", "elastic-scratch")),
    FRICTION_ARM: (("friction-lc+residual", "friction-lc-residual"), ("rigid-lc+residual", "rigid-lc-residual"),
                   ("scratch", "friction-scratch")),
}
