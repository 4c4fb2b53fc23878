"""The scenarios beyond the papers: robustness sweeps, envelope maps, basins of attraction, the
designs compared under imperfections, and the quick default run."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from baselines.conditions import Condition, conditions_for
from eval.case import Case, Grid, Scenario, Sweep
from eval.designs import ANALYTIC_DESIGNS, LEARNED_DESIGNS, POLICIES, POLICY_DIR, RULE_DESIGNS
from eval.scenarios_papers import FRICTION_H_D
from lc_envs.plants import ARM, ELASTIC_ARM, ELASTIC_JOINT_ARM, FRICTION_ARM

_F, _E = FRICTION_ARM, ELASTIC_ARM

# --- robustness sweeps ------------------------------------------------------------------------


def _sweep(name: str, description: str, env_id: str, env_kwargs: dict[str, Any],
           groups: tuple[tuple[str, str, dict[str, Any]], ...], parameter: str, values: tuple[float, ...],
           apply: Callable[[float], tuple[dict[str, Any], dict[str, Any]]],
           metrics: tuple[str, ...] = ("energy_rmse", "orbit_error")) -> Scenario:
    """A sweep: every group (label, controller, options) at every value; apply(value) gives the
    (env keywords, controller options) that the value sets."""
    cases = []
    for label, controller, ctrl_kwargs in groups:
        for value in values:
            env_update, ctrl_update = apply(value)
            cases.append(Case(f"{label}@{value:g}", env_id, controller, {**env_kwargs, **env_update},
                              {**ctrl_kwargs, **ctrl_update}, sweep_value=value, group=label))
    return Scenario(name=name, description=description, cases=tuple(cases), episodes=3,
                    sweep=Sweep(parameter, metrics))


_ELASTIC_SWEEP_ENV = {"H_d": 1.0, "episode_seconds": 10.0, "initial_state": "random", "torque_limit": 1e4}
_ELASTIC_GROUPS = (("elastic-lc", "elastic-lc", {}),
                   ("cascaded-full", "cascaded", {"K_tau": 1e4, "D_tau": 160.0, "feedforward": "full"}))
_FRICTION_SWEEP_ENV = {"H_d": FRICTION_H_D, "episode_seconds": 20.0, "initial_state": "random"}
_ADAPTIVE_GROUPS = (("friction-lc", "friction-lc", {}), ("friction-lc+projection", "friction-lc", {"projection": True}))
_DEFAULT_FRICTION = 0.25

SWEEPS = (
    _sweep("sweep-mass", "Controller-model mass error: ElasticArm, every link mass and inertia of the controller's "
           "model scaled by 0.7 ... 1.3 (plant nominal), 3 seeded random starts per point",
           _E, _ELASTIC_SWEEP_ENV, _ELASTIC_GROUPS, "controller model mass scale", (0.7, 0.85, 1.0, 1.15, 1.3),
           lambda v: ({}, {"model_mass_scale": v})),
    _sweep("sweep-friction", "Plant friction 0.5 ... 3 times the default (f_v = f_c = 0.25 on every joint): "
           "FrictionArm, rigid-lc against friction-lc", _F, _FRICTION_SWEEP_ENV,
           (("rigid-lc", "rigid-lc", {}), ("friction-lc", "friction-lc", {})), "friction scale",
           (0.5, 1.0, 1.5, 2.0, 3.0),
           lambda v: ({"viscous_friction": v * _DEFAULT_FRICTION, "coulomb_friction": v * _DEFAULT_FRICTION}, {}),
           metrics=("energy_rmse", "H_final_mean", "orbit_error")),
    _sweep("sweep-obs-noise", "Observation noise (std on every joint angle and velocity, rad and rad/s): "
           "FrictionArm, the adaptive law with and without projection", _F, _FRICTION_SWEEP_ENV, _ADAPTIVE_GROUPS,
           "observation noise std", (0.0, 1e-4, 1e-3, 3e-3, 1e-2), lambda v: ({"obs_noise": v}, {})),
    _sweep("sweep-delay", "Actuation delay of 0 ... 8 control periods (1 ms each): ElasticArm, elastic-lc against "
           "the cascade with full feedforward", _E, _ELASTIC_SWEEP_ENV, _ELASTIC_GROUPS, "action delay [control periods]",
           (0, 1, 2, 4, 8), lambda v: ({"action_delay": int(v)}, {})),
    _sweep("sweep-push", "Push magnitude: one upward impulse at the palm at 10 s, 0 ... 3 N s: FrictionArm, the "
           "adaptive law with and without projection", _F, _FRICTION_SWEEP_ENV, _ADAPTIVE_GROUPS,
           "push impulse [N s]", (0.0, 0.5, 1.0, 2.0, 3.0),
           lambda v: ({"pushes": [{"time": 10.0, "site": "palm", "impulse": [0.0, 0.0, v]}] if v > 0 else None}, {}),
           metrics=("energy_rmse", "H_final_mean", "orbit_error")),
)

# --- envelope maps: where each design sustains the cycle ----------------------------------------

#: desired energies of the maps [J]: well below and above each arm's default (0.2 J, 1 J)
ENVELOPE_H_D = {_F: (0.025, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5, 0.8), _E: (0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0)}
#: plant friction f_v = f_c on every joint [N m s/rad, N m] (default 0.25)
ENVELOPE_FRICTION = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5)
#: controller-model mass scales (the plant is nominal): dense near 1, since the constraint
#: offset of a wrong gravity model grows like |1 − s| (2.3 mm at 1 %) and the criterion is 1 mm
ENVELOPE_MASS = (0.8, 0.95, 0.99, 0.997, 1.0, 1.003, 1.01, 1.05, 1.2)
#: episodes long enough for the decision, no longer: in 15 s FrictionArm episodes every start
#: that reached the cycle had converged by 6.9 s (final window of a 10 s episode: 8 ... 10 s);
#: in 8 s ElasticArm episodes every start from H_d = 0.25 J up had converged by 2.3 s (window
#: of a 5 s episode: 4 ... 5 s; at 0.1 J convergence takes 5 ... 6.3 s, so the map starts at 0.25 J)
ENVELOPE_SECONDS = {_F: 10.0, _E: 5.0}
_MAP_RECORD_HZ = 200.0


def _envelope(name: str, description: str, env_id: str, groups, y_values, y_apply, y_parameter: str,
              y_log: bool = False) -> Scenario:
    cases = []
    for label, controller, options in groups:
        for y in y_values:
            env_update, ctrl_update = y_apply(y)
            for h_d in ENVELOPE_H_D[env_id]:
                cases.append(Case(f"{label}@H_d={h_d:g},{y_parameter.split()[0]}={y:g}", env_id, controller,
                                  {"H_d": h_d, "episode_seconds": ENVELOPE_SECONDS[env_id], "initial_state": "random",
                                   **env_update}, {**options, **ctrl_update}, record_hz=_MAP_RECORD_HZ,
                                  group=label, grid_value=(h_d, y)))
    return Scenario(name=name, description=description, cases=tuple(cases), episodes=3,
                    grid=Grid("H_d [J]", y_parameter, x_log=True, y_log=y_log), floquet=False)


ENVELOPE_FRICTION_MAP = _envelope(
    "envelope-friction",
    "Where Paper F's designs sustain the cycle: FrictionArm, H_d (0.025 ... 0.8 J) x plant friction f_v = f_c "
    "(0.05 ... 0.5), rigid-lc, friction-lc and friction-lc with projection, 3 seeded random starts per point, 10 s",
    _F, (("rigid-lc", "rigid-lc", {}), ("friction-lc", "friction-lc", {}),
         ("friction-lc+projection", "friction-lc", {"projection": True})),
    ENVELOPE_FRICTION, lambda f: ({"viscous_friction": f, "coulomb_friction": f}, {}), "friction f_v = f_c")
ENVELOPE_ELASTIC_MAP = _envelope(
    "envelope-elastic",
    "Where Paper E's designs sustain the cycle: ElasticArm, H_d (0.25 ... 4 J) x controller-model mass scale "
    "(0.8 ... 1.2, plant nominal), elastic-lc and the cascade with and without feedforward, 3 seeded random starts "
    "per point, 5 s",
    _E, (("elastic-lc", "elastic-lc", {}), ("cascaded-none", "cascaded", {"feedforward": "none"}),
         ("cascaded-full", "cascaded", {"feedforward": "full"})),
    ENVELOPE_MASS, lambda s: ({}, {"model_mass_scale": s}), "mass scale of the controller's model")

#: random-start noise levels of the basin curves [rad, rad/s]
BASIN_NOISE = (0.02, 0.05, 0.1, 0.2, 0.3, 0.5)
BASIN = Scenario(
    name="basin",
    description=(
        "Basins of attraction: the fraction of seeded random starts that reach the cycle as the start's distance from "
        "the submanifold grows (reset_noise_scale), each analytic controller on its arm at its default H_d, 20 starts "
        "per level"
    ),
    cases=tuple(
        Case(f"{controller}@{noise:g}", env_id, controller,
             {"episode_seconds": ENVELOPE_SECONDS[env_id], "initial_state": "random", "reset_noise_scale": noise},
             record_hz=_MAP_RECORD_HZ, sweep_value=noise, group=controller)
        for env_id, controllers in ((_F, ("rigid-lc", "friction-lc")), (_E, ("elastic-lc", "cascaded")))
        for controller in controllers for noise in BASIN_NOISE
    ),
    episodes=20,
    sweep=Sweep("random-start noise std [rad, rad/s]", ("cycle_reached",)),
    floquet=False,
)

# --- the designs compared under imperfections ------------------------------------------------

#: first evaluation seed of the design comparisons: training used its run's seed (0) and the
#: streams after it, the periodic evaluations during training 10000 + k
DESIGN_FIRST_SEED = 20_000
#: the residual environments' episodes (RESIDUAL_DEFAULTS), for every design alike
_DESIGN_ENV = {"episode_seconds": 10.0, "initial_state": "random"}


def _under(designs: tuple[tuple, ...], condition: str) -> tuple[tuple, ...]:
    """The designs of a table (their last field: the conditions they run under, None for every
    one) that run under ``condition``."""
    return tuple(d for d in designs if d[-1] is None or condition in d[-1])


def _model_side(condition: Condition) -> bool:
    """Whether a condition changes the controllers' model (and nothing else)."""
    return bool(condition.controller_kwargs)


def _designs(name: str, env_id: str, robot: str | None = None, floquet: bool = True,
             which: Callable[[Condition], bool] | None = None) -> Scenario:
    """The designs of ``env_id`` under its conditions (those ``which`` accepts, default every one)."""
    plant = {} if robot is None else {"robot": robot}
    conditions = tuple(c for c in conditions_for(env_id) if which is None or which(c))
    cases = []
    for condition in conditions:
        # the return maps on the nominal plant only: under every condition they would double
        # designs-elastic's time (about 25 s a case, 71 cases), and the comparison is the errors
        nominal = floquet and condition.name == "nominal"
        for design, controller, options, _ in _under(ANALYTIC_DESIGNS[env_id], condition.name):
            cases.append(Case(f"{design}@{condition.name}", env_id, controller,
                              {**_DESIGN_ENV, **plant, **condition.env_kwargs}, {**options, **condition.controller_kwargs},
                              group=design, design=design, condition=condition.name, floquet=nominal))
        for design, rule, rid, kwargs, _ in _under(RULE_DESIGNS[env_id], condition.name):
            cases.append(Case(f"{design}@{condition.name}", rid, rule, condition.residual_env_kwargs({**kwargs, **plant}),
                              group=design, design=design, condition=condition.name, floquet=nominal))
        for design, policy, _ in _under(LEARNED_DESIGNS[env_id], condition.name):
            spec = POLICIES[policy]
            # a gated design's return map on the nominal plant is its rule's: on the settled cycle
            # the gate's signal (the base's filtered constraint error, its adaptation's misfit)
            # stays far below the gate (baselines.supervision)
            gated = spec.env_kwargs.get("gate") is not None
            cases.append(Case(f"{design}@{condition.name}", spec.env_id, f"{spec.algo}+{spec.base}",
                              condition.residual_env_kwargs(spec.env_kwargs), policy_dir=str(POLICY_DIR / policy),
                              group=design, design=design, condition=condition.name, floquet=nominal and not gated))
    arm = env_id.split("/")[1].split("-")[0] + ("" if robot is None else f" ({robot})")
    names = ", ".join(c.name for c in conditions)
    designs = ", ".join(dict.fromkeys(c.design for c in cases))
    return Scenario(name=name, description=(
        f"The designs compared on {arm}: {designs}, under {names}; 5 seeded random starts never used in "
        f"training, 10 s" + ("; the learned designs are the shipped eval/policies/ (benchmarks/train_designs.py)"
                             if any(c.policy_dir for c in cases) else "")
        + ("; Floquet multipliers on the nominal plant" if floquet else "")),
        cases=tuple(cases), episodes=5, first_seed=DESIGN_FIRST_SEED, floquet=floquet)


#: ElasticArm's designs in two scenarios, each within 20 minutes on two cores: the nominal plant,
#: the sensing and the plant-side conditions (where learning has a place), and the errors of the
#: controllers' model alone (the adaptation's own class, where it ends at the exact model's
#: precision), whose return maps are those of the nominal plant
DESIGNS_ELASTIC = _designs("designs-elastic", _E, which=lambda c: not _model_side(c))
DESIGNS_ELASTIC_MODEL = _designs("designs-elastic-model", _E, floquet=False, which=_model_side)
DESIGNS_FRICTION = _designs("designs-friction", _F)
#: the catalogue robot of ``designs-robots``, in both variants
DESIGNS_ROBOT = "panda"
_ROBOT_PARTS = (_designs("designs-arm", ARM, DESIGNS_ROBOT, floquet=False),
                _designs("designs-elastic-joint-arm", ELASTIC_JOINT_ARM, DESIGNS_ROBOT, floquet=False))
#: without the Floquet phase: the return maps of 320 robot episodes would take the scenario past
#: its 20 minutes on the 2-core machine (the multipliers of the papers' arms are in the others)
DESIGNS_ROBOTS = Scenario(
    name="designs-robots",
    description=(f"The designs compared on the catalogue robot {DESIGNS_ROBOT} (needs the [robots] extra): "
                 + "; ".join(part.description.split(";")[0].replace("The designs compared on ", "") for part in _ROBOT_PARTS)
                 + "; 5 seeded random starts, 10 s, no Floquet phase"),
    cases=tuple(case for part in _ROBOT_PARTS for case in part.cases), episodes=5, first_seed=DESIGN_FIRST_SEED,
    floquet=False)

# --- the quick default run -------------------------------------------------------------------

_QUICK_ELASTIC = {"episode_seconds": 5.0, "initial_state": "random"}
_QUICK_FRICTION = {"episode_seconds": 10.0, "initial_state": "random"}
DEFAULT = Scenario(
    name="default",
    description="Quick look: each environment with its analytic controllers, short episodes from seeded random starts",
    cases=(
        Case("elasticarm-elastic-lc", _E, "elastic-lc", _QUICK_ELASTIC),
        Case("elasticarm-cascaded", _E, "cascaded", _QUICK_ELASTIC),
        Case("frictionarm-rigid-lc", _F, "rigid-lc", _QUICK_FRICTION),
        Case("frictionarm-friction-lc", _F, "friction-lc", _QUICK_FRICTION),
    ),
    episodes=2,
    notes=("elasticarm-cascaded is Paper E's cascade in its default form, a PD torque loop without feedforward, "
           "and fails by design: the loop lags the desired spring torque by about D_tau/K_tau = 16 ms, the lagging "
           "torque does net positive work, and H settles about 66 % above H_d (docs/harness.md); with "
           "feedforward='full' it reaches the cycle.",),
)
