"""The designs compared under imperfections: conditions, the design scenarios, the shipped policies."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import lc_envs
import lc_envs.registration
from baselines.conditions import CONDITIONS, conditions_for, get_condition
from baselines.learned import LearnedPolicy
from eval.designs import ANALYTIC_DESIGNS, LEARNED_DESIGNS, POLICIES, POLICY_DIR, RULE_DESIGNS
from eval.records import read_episodes
from eval.report import finish_run
from eval.runner import RunOptions, case_env, make_policy, run_cases
from eval.scenarios import Case, Scenario, get_scenario
from lc_envs.plants import ARM, ELASTIC_ARM, ELASTIC_JOINT_ARM, FRICTION_ARM

E, F = ELASTIC_ARM, FRICTION_ARM


def test_unknown_or_misplaced_conditions_are_clear_errors():
    with pytest.raises(ValueError, match="unknown condition 'mass'; known: nominal"):
        get_condition("mass")
    with pytest.raises(ValueError, match="applies to lc_envs/FrictionArm-v0, not to lc_envs/ElasticArm-v0"):
        get_condition("friction-x2").check_plant(E)
    assert [c.name for c in conditions_for("lc_envs/ElasticArmResidual-v0")][0] == "nominal"
    assert {c.name for c in conditions_for(E)} >= {"model-mass-10%", "model-mass+10%", "delay-3", "obs-noise"}
    assert {c.name for c in conditions_for(F)} >= {"model-mass+20%", "friction-x2", "low-energy"}


def test_a_condition_fixes_a_residual_base_and_leaves_scratch_without_a_model():
    condition = CONDITIONS["model-mass+20%"]
    residual = condition.residual_env_kwargs({"base": "friction-lc", "base_randomization": {"model_mass_scale": [1, 2]},
                                              "base_kwargs": {"projection": True}})
    assert residual == {"base": "friction-lc", "base_kwargs": {"projection": True, "model_mass_scale": 1.2}}
    assert condition.residual_env_kwargs({"base": "none"}) == {"base": "none"}
    assert CONDITIONS["delay-3"].residual_env_kwargs({"base": "none"}) == {"base": "none", "action_delay": 3}


@pytest.mark.parametrize(("names", "env_ids"), [(("designs-elastic", "designs-elastic-model"), (E,)),
                                                (("designs-friction",), (F,)),
                                                (("designs-robots",), (ARM, ELASTIC_JOINT_ARM))])
def test_design_scenarios_cover_every_design_under_every_condition(names, env_ids):
    scenarios = [get_scenario(name) for name in names]
    for env_id in env_ids:
        cases = [c for s in scenarios for c in s.cases if lc_envs.registration.plant_id(c.env_id) == env_id]
        assert len({c.name for c in cases}) == len(cases)  # no case in two of them
        pairs = {(c.design, c.condition) for c in cases}
        designs = {c.design for c in cases}
        runs_under = {d: conditions for d, *_, conditions in (*ANALYTIC_DESIGNS[env_id], *LEARNED_DESIGNS[env_id],
                                                              *RULE_DESIGNS[env_id])}
        assert pairs == {(d, c.name) for d in designs for c in conditions_for(env_id)
                         if runs_under.get(d) is None or c.name in runs_under[d]}
        assert all(set(conditions) <= {c.name for c in conditions_for(env_id)}
                   for conditions in runs_under.values() if conditions is not None)
        assert ({d for d, *_ in LEARNED_DESIGNS[env_id]} | {d for d, *_ in ANALYTIC_DESIGNS[env_id]}
                | {d for d, *_ in RULE_DESIGNS[env_id]}) == designs
        assert any(d.endswith("+adaptation") for d in designs) and RULE_DESIGNS[env_id]
        # the plant-side conditions are among them: outside the adaptation's model class
        assert any("payload" in c.env_kwargs for c in cases)
    # training and its evaluations use other seeds
    assert all(s.episodes >= 5 and s.first_seed >= 20_000 for s in scenarios)
    for case in (c for s in scenarios for c in s.cases):
        if case.policy_dir is not None:  # the shipped policy, under the condition's base and plant
            assert "base_randomization" not in case.env_kwargs and "plant_randomization" not in case.env_kwargs
            if case.condition == "nominal":  # nothing of the training plant: the delay, the noise
                assert not {"action_delay", "obs_noise", "payload"} & set(case.env_kwargs)


def test_an_adaptive_design_is_its_controller_with_adaptation_under_the_condition():
    case = next(c for c in get_scenario("designs-elastic-model").cases
                if c.name == "elastic-lc+adaptation@model-mass+10%")
    env = case_env(case.env_id, case.env_kwargs)
    policy = make_policy(case, env)
    assert policy.adaptation is not None and np.all(policy.gains.model_mass_scale == 1.1)


#: the shipped policies: those the design scenarios use
_SHIPPED = sorted({policy for designs in LEARNED_DESIGNS.values() for _, policy, _ in designs})


@pytest.mark.parametrize("policy", _SHIPPED)
def test_shipped_policies_match_their_specs(policy):
    directory = POLICY_DIR / policy
    config = json.loads((directory / "config.json").read_text())
    spec = POLICIES[policy]
    assert config["env_id"] == spec.env_id and config["seed"] == spec.seed and config["algo"] == spec.algo
    assert config["env_kwargs"] == spec.trained_env_kwargs  # the keywords under its training condition
    learned = LearnedPolicy(directory)
    env = gym.make(spec.env_id, **spec.trained_env_kwargs)
    obs, _ = env.reset(seed=0)
    learned.check_env(env)
    action = learned.act(obs)
    assert action.shape == env.action_space.shape and np.all(np.abs(action) <= 1.0)


def test_shipped_policies_are_small():
    assert sum(f.stat().st_size for f in POLICY_DIR.rglob("*") if f.is_file()) < 20e6


def test_a_policy_refuses_an_environment_of_another_layout():
    learned = LearnedPolicy(POLICY_DIR / "friction-lc-residual")
    with pytest.raises(ValueError, match="trained on lc_envs/FrictionArmResidual-v0"):
        learned.check_env(gym.make("lc_envs/ElasticArmResidual-v0"))
    with pytest.raises(ValueError, match="observation"):  # same id, another observation layout
        learned.check_env(gym.make("lc_envs/FrictionArmResidual-v0", mode="torque"))


def test_a_design_comparison_records_design_and_condition_and_draws_its_bars(tmp_path):
    cases = tuple(Case(f"{design}@{condition}", F, controller, {"episode_seconds": 0.5, **get_condition(condition).env_kwargs},
                       get_condition(condition).controller_kwargs, design=design, condition=condition)
                  for design, controller in (("friction-lc", "friction-lc"), ("rigid-lc", "rigid-lc"))
                  for condition in ("nominal", "model-mass+20%"))
    scenario = Scenario("tiny-designs", "test", cases)
    results = run_cases(cases, [0, 1], tmp_path, RunOptions(floquet=False, show_progress=False))
    finish_run(scenario, results, tmp_path)
    records = read_episodes(tmp_path / "episodes.jsonl")
    assert {(r["design"], r["condition"]) for r in records} == {(c.design, c.condition) for c in cases}
    assert (tmp_path / "plots" / "designs.png").stat().st_size > 10_000
    assert "plots/designs.png" in (tmp_path / "report.md").read_text()


def test_the_design_tables_give_each_design_its_ratio_to_its_base_start_by_start(tmp_path):
    from eval.design_tables import design_tables

    rows = []
    for seed, (base, adapted) in enumerate([(0.2, 0.02), (0.1, 0.05)]):
        for design, energy in (("friction-lc", base), ("friction-lc+adaptation", adapted)):
            rows.append({"case": f"{design}@nominal", "seed": seed, "design": design, "condition": "nominal",
                         "env": "lc_envs/FrictionArm-v0", "controller": design,
                         "metrics": {"diverged": False, "energy_rmse": energy, "constraint_rmse": 1e-3,
                                     "cycle_reached": 1.0, "floquet_max": None}})
    (tmp_path / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    table = design_tables(tmp_path)
    assert "| friction-lc | 0.15 |" in table
    assert "| friction-lc+adaptation | 0.035 [0.1–0.5×] |" in table  # 0.02/0.2 and 0.05/0.1
    assert "| friction-lc+adaptation | 2 |" in table


def test_a_design_over_training_seeds_has_a_row_per_seed_and_their_mean(tmp_path):
    from eval.design_tables import design_tables

    rows = []
    energies = {"friction-lc+adaptation": (0.1, 0.2), "friction-lc+adaptation+residual-payload-s0": (0.01, 0.04),
                "friction-lc+adaptation+residual-payload-s1": (0.03, 0.1)}
    for design, per_start in energies.items():
        for condition in ("nominal", "payload-0.5kg"):
            if design.endswith("-s1") and condition == "nominal":
                continue  # a design may run under some conditions only
            for seed, energy in enumerate(per_start):
                rows.append({"case": f"{design}@{condition}", "seed": seed, "design": design, "condition": condition,
                             "env": "lc_envs/FrictionArm-v0", "controller": design,
                             "metrics": {"diverged": False, "energy_rmse": energy, "constraint_rmse": 1e-3,
                                         "cycle_reached": float(seed), "floquet_max": None}})
    (tmp_path / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    table = design_tables(tmp_path)
    # each seed against the base start by start (0.01/0.1, 0.04/0.2; 0.03/0.1, 0.1/0.2)
    assert "| friction-lc+adaptation+residual-payload-s0 | 0.025 [0.1–0.2×] | 0.025 [0.1–0.2×] |" in table
    assert "| friction-lc+adaptation+residual-payload-s1 | – | 0.065 [0.3–0.5×] |" in table
    # the mean of the seeds' means, the ratios over every seed and start; where one seed ran, its own
    assert ("| friction-lc+adaptation+residual-payload (mean of 2 seeds) | 0.025 [0.1–0.2×] | 0.045 [0.1–0.5×] |"
            in table)
    # starts on the cycle, the mean over the seeds that ran (one on the nominal plant)
    assert "| friction-lc+adaptation+residual-payload (mean of 2 seeds) | 1 | 1 |" in table
