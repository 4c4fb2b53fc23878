"""Named sets of evaluation cases (``lc-eval --scenario NAME``), with the expectations they check.

A case is one (environment, keywords, controller, options) combination, run for a list of
seeds; an expectation (:mod:`eval.expectations`) is a check of the per-case summary (means
over seeds) that the runner evaluates and reports in ``summary.json``/``summary.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from baselines.conditions import conditions_for
from eval.designs import ANALYTIC_DESIGNS, LEARNED_DESIGNS, POLICIES, POLICY_DIR
from eval.expectations import Expectation, Value
from lc_envs.plants import ELASTIC_ARM, FRICTION_ARM

__all__ = ["SCENARIOS", "Case", "Grid", "Scenario", "Sweep", "get_scenario"]


@dataclass(frozen=True)
class Case:
    """One evaluated configuration.

    Attributes:
        name: case name (unique in its scenario; part of the output contract).
        env_id: Gymnasium id.
        controller: registry name of the controller (``zero-residual``: the residual action
            a ≡ 0 on the residual environment ``env_id``).
        env_kwargs: keywords for ``gym.make``.
        controller_kwargs: overrides for ``baselines.make_controller``.
        record_hz: recorded samples per simulated second (metrics use the recorded series).
        sweep_value: the swept parameter's value, in a sweep scenario.
        group: the line this case belongs to in a sweep plot, or the map in a grid scenario
            (default: the controller).
        policy_dir: an ``lc-train`` run directory: the case runs that trained policy (on the
            residual environment ``env_id``) instead of a registry controller.
        grid_value: the (x, y) point of a grid scenario.
        design: the design the case evaluates (e.g. ``elastic-lc+residual``), in a comparison
            of designs; recorded in every episode.
        condition: the imperfection condition (:mod:`baselines.conditions`) it runs under;
            recorded in every episode.
    """

    name: str
    env_id: str
    controller: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    controller_kwargs: dict[str, Any] = field(default_factory=dict)
    record_hz: float = 1000.0
    sweep_value: float | None = None
    group: str | None = None
    policy_dir: str | None = None
    grid_value: tuple[float, float] | None = None
    design: str | None = None
    condition: str | None = None

    @property
    def label(self) -> str:
        return self.group or self.controller


@dataclass(frozen=True)
class Sweep:
    """A scenario whose cases vary one parameter: plotted as metric against parameter
    (on log-log axes with ``log``)."""

    parameter: str
    metrics: tuple[str, ...]
    log: bool = False


@dataclass(frozen=True)
class Grid:
    """A scenario whose cases cover a grid of two parameters: one map per group (success
    fraction ``cycle_reached`` and the relative energy error), and the success boundaries of
    all groups overlaid."""

    x_parameter: str
    y_parameter: str
    x_log: bool = False
    y_log: bool = False


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    cases: tuple[Case, ...]
    episodes: int = 1
    expectations: tuple[Expectation, ...] = ()
    sweep: Sweep | None = None
    grid: Grid | None = None
    #: compute Floquet multipliers (off for maps of hundreds of cases: their runs decide success)
    floquet: bool = True
    #: the first seed when the command line gives none (e.g. seeds no training run used)
    first_seed: int = 0


# --- Paper F Sec. IV in simulation ----------------------------------------------------------

FRICTION_H_D = 0.2
#: three moderate pushes at the palm, as a person's push (Fig. 6/7): energy jumps of the order of H_d
FRICTION_PUSHES = (
    {"time": 15.0, "site": "palm", "impulse": [1.0, 0.0, 0.0]},
    {"time": 25.0, "site": "palm", "impulse": [-1.0, 0.0, 0.0]},
    {"time": 35.0, "site": "palm", "impulse": [0.0, 0.0, 0.6]},
)
FRICTION_PAPER_ENV = {"H_d": FRICTION_H_D, "episode_seconds": 60.0, "pushes": list(FRICTION_PUSHES)}
#: controller model error of the mismatch case: every link mass (and inertia) +20 %
MISMATCH_MASS_SCALE = 1.2

_F = FRICTION_ARM
FRICTION_PAPER = Scenario(
    name="friction-paper",
    description=(
        "Paper F Sec. IV in simulation: FrictionArm with viscous and Coulomb friction, K_H = 5 s/rad^2, "
        "H_d = 0.2 J, 60 s episodes with pushes at the palm at 15, 25 and 35 s; final window 48-60 s"
    ),
    cases=(
        Case("uncompensated", _F, "rigid-lc", FRICTION_PAPER_ENV),
        Case("compensated", _F, "friction-lc", FRICTION_PAPER_ENV),
        Case("compensated-mismatch", _F, "friction-lc", FRICTION_PAPER_ENV,
             {"model_mass_scale": MISMATCH_MASS_SCALE}),
        Case("compensated-projection", _F, "friction-lc", FRICTION_PAPER_ENV, {"projection": True}),
    ),
    expectations=(
        Expectation(Value("uncompensated", "H_final_mean"), "<=", FRICTION_H_D, factor=0.5,
                    source="0.5 H_d; Fig. 6, no sustained oscillation"),
        Expectation(Value("compensated", "energy_rmse"), "<=", FRICTION_H_D, factor=0.05, source="0.05 H_d; Fig. 7/8"),
        Expectation(Value("compensated", "constraint_rmse"), "<=", 1e-3),
        Expectation(Value("compensated-mismatch", "H_final_mean"), "<=", FRICTION_H_D, factor=0.25,
                    around=FRICTION_H_D, source="0.25 H_d"),
        Expectation(Value("compensated-mismatch", "energy_rmse"), ">", Value("compensated", "energy_rmse")),
    ),
)

BIG_PUSH_ENV = {"H_d": FRICTION_H_D, "episode_seconds": 40.0,
                "pushes": [{"time": 15.0, "site": "palm", "impulse": [0.0, 0.0, 2.0]}]}
FRICTION_BIGPUSH = Scenario(
    name="friction-bigpush",
    description=(
        "Beyond the paper: one large push (2 N s up at the palm at 15 s, H jumps to ~5 J = 25 H_d); the pure "
        "adaptive law against the projection of the friction estimate onto the dissipative set"
    ),
    cases=(
        Case("pure", _F, "friction-lc", BIG_PUSH_ENV),
        Case("projection", _F, "friction-lc", BIG_PUSH_ENV, {"projection": True}),
    ),
    expectations=(
        Expectation(Value("projection", "H_final_mean"), "<=", FRICTION_H_D, factor=0.05, around=FRICTION_H_D,
                    source="0.05 H_d: back at H_d after the push"),
    ),
)

FRICTION_LEVELS = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5)
FRICTION_SWEEP = Scenario(
    name="friction-sweep",
    description=(
        "Where Paper F's regime exists: FrictionArm with f_v = f_c = f on every joint, H_d = 0.2 J, 40 s from the "
        "paper start without pushes; H_final_mean of rigid-lc and friction-lc against f"
    ),
    cases=tuple(
        Case(f"{ctrl}-f{f:g}", _F, ctrl, {"H_d": FRICTION_H_D, "episode_seconds": 40.0, "viscous_friction": f,
                                         "coulomb_friction": f}, sweep_value=f)
        for ctrl in ("rigid-lc", "friction-lc") for f in FRICTION_LEVELS
    ),
    sweep=Sweep("friction level f_v = f_c [N m s/rad, N m]", ("H_final_mean", "constraint_rmse")),
)

# --- Paper E Sec. V --------------------------------------------------------------------------

_E = ELASTIC_ARM
#: H_d = 1 J for 20 s, then 0 for 20 s, from the paper start; no input constraints, as in the
#: paper (the K_tau = 1e8 cascade spins the rotors to ~300 rad/s in its first milliseconds)
ELASTIC_PAPER_ENV = {"H_d": [[0.0, 1.0], [20.0, 0.0]], "episode_seconds": 40.0, "initial_state": "paper",
                     "torque_limit": 1e9, "max_joint_velocity": 1e4}


_ZOH = {"discretization": "zoh"}
ELASTIC_PAPER = Scenario(
    name="elastic-paper",
    description=(
        "Paper E Sec. V: ElasticArm from the paper start (off the submanifold), H_d = 1 J for 20 s then 0 for 20 s; "
        "elastic-lc with alpha = 0 and 30 (and 30 with the alpha terms on the unnormalized nullspace base), the "
        "cascaded design (PD torque loop) at K_tau = 1e4 and 1e8 and with full feedforward at 1e4; every design in "
        "its exact sampled realization and, suffix -zoh, with a zero-order hold of the continuous law"
    ),
    cases=(
        Case("alpha0", _E, "elastic-lc", ELASTIC_PAPER_ENV, {"alpha": 0.0}),
        Case("alpha30", _E, "elastic-lc", ELASTIC_PAPER_ENV, {"alpha": 30.0}),
        Case("alpha30-cross", _E, "elastic-lc", ELASTIC_PAPER_ENV, {"alpha": 30.0, "z_normalization": "cross"}),
        Case("alpha0-zoh", _E, "elastic-lc", ELASTIC_PAPER_ENV, {"alpha": 0.0, **_ZOH}),
        Case("alpha30-zoh", _E, "elastic-lc", ELASTIC_PAPER_ENV, {"alpha": 30.0, **_ZOH}),
        Case("cascaded-1e4", _E, "cascaded", ELASTIC_PAPER_ENV, {"K_tau": 1e4, "D_tau": 160.0, "feedforward": "none"}),
        Case("cascaded-1e8", _E, "cascaded", ELASTIC_PAPER_ENV,
             {"K_tau": 1e8, "D_tau": 16.0**3, "feedforward": "none"}),
        Case("cascaded-1e4-full", _E, "cascaded", ELASTIC_PAPER_ENV,
             {"K_tau": 1e4, "D_tau": 160.0, "feedforward": "full"}),
        Case("cascaded-1e4-zoh", _E, "cascaded", ELASTIC_PAPER_ENV,
             {"K_tau": 1e4, "D_tau": 160.0, "feedforward": "none", **_ZOH}),
        Case("cascaded-1e4-full-zoh", _E, "cascaded", ELASTIC_PAPER_ENV,
             {"K_tau": 1e4, "D_tau": 160.0, "feedforward": "full", **_ZOH}),
    ),
    expectations=(
        *(Expectation(Value(c, "constraint_rmse", phase=k), "<=", 1e-3, source="Fig. 5")
          for c in ("alpha0", "alpha30", "alpha0-zoh", "alpha30-zoh") for k in (1, 2)),
        *(Expectation(Value(c, "energy_rmse", phase=1), "<=", 0.01, source="Fig. 6")
          for c in ("alpha0", "alpha30", "alpha0-zoh", "alpha30-zoh")),
        *(Expectation(Value(c, "H_final_mean", phase=2), "<=", 0.02, source="Fig. 6")
          for c in ("alpha0", "alpha30", "alpha0-zoh", "alpha30-zoh")),
        Expectation(Value("alpha0", "energy_rmse", phase=1), "<=", 1e-4, source="exact realization: no hold offset"),
        Expectation(Value("alpha0", "constraint_rmse", phase=1), "<=", 1e-6, source="exact realization"),
        *(Expectation(Value(f"alpha30{s}", "ke_constraint_settle_time"), "<",
                      Value(f"alpha0{s}", "ke_constraint_settle_time"), source="Figs. 7-8") for s in ("", "-zoh")),
        Expectation(Value("cascaded-1e8", "energy_rmse", phase=1), "<=", 0.05, source="Fig. 9"),
        Expectation(Value("cascaded-1e4", "energy_rmse", phase=1), ">=", Value("cascaded-1e8", "energy_rmse", phase=1),
                    factor=2.0, source="Fig. 9"),
    ),
)

#: control periods of the discretization scenario [s]; the plant is integrated at 0.25 ms throughout
CONTROL_PERIODS = (2e-3, 1e-3, 5e-4, 2.5e-4)
_DISCRETIZATION_DESIGNS = (
    ("elastic-lc", "elastic-lc", {}),
    ("cascaded-full", "cascaded", {"K_tau": 1e4, "D_tau": 160.0, "feedforward": "full"}),
    ("cascaded-none", "cascaded", {"K_tau": 1e4, "D_tau": 160.0, "feedforward": "none"}),
)
DISCRETIZATION = Scenario(
    name="discretization",
    description=(
        "Sampled realizations against the control period (2, 1, 0.5, 0.25 ms): each elastic design with the exact "
        "torque loop and with a zero-order hold, H_d = 1 J for 20 s from the paper start, plant at 0.25 ms"
    ),
    cases=tuple(
        Case(f"{label}-{realization}@{dt * 1e3:g}ms", _E, controller,
             {**ELASTIC_PAPER_ENV, "H_d": 1.0, "episode_seconds": 20.0, "control_dt": dt, "physics_dt": 2.5e-4},
             {**options, "discretization": realization}, sweep_value=dt * 1e3, group=f"{label} ({realization})")
        for label, controller, options in _DISCRETIZATION_DESIGNS for realization in ("exact", "zoh")
        for dt in CONTROL_PERIODS
    ),
    sweep=Sweep("control period [ms]", ("energy_rmse", "constraint_rmse"), log=True),
    expectations=tuple(
        Expectation(Value(f"elastic-lc-exact@{dt * 1e3:g}ms", "energy_rmse"), "<",
                    Value(f"elastic-lc-zoh@{dt * 1e3:g}ms", "energy_rmse"), factor=0.1,
                    source="the hold offset removed") for dt in CONTROL_PERIODS
    ),
)

CASCADE_VARIANTS = Scenario(
    name="cascade-variants",
    description=(
        "Which cascade reproduces Fig. 9: the three torque-loop feedforward variants at K_tau = 1e4 and 1e8, "
        "H_d = 1 J for 20 s from the paper start"
    ),
    cases=tuple(
        Case(f"{ff}-{label}", _E, "cascaded", {**ELASTIC_PAPER_ENV, "H_d": 1.0, "episode_seconds": 20.0},
             {"K_tau": k, "D_tau": d, "feedforward": ff})
        for ff in ("none", "first", "full") for label, k, d in (("1e4", 1e4, 160.0), ("1e8", 1e8, 16.0**3))
    ),
)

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


def _designs(name: str, env_id: str) -> Scenario:
    cases = []
    for condition in conditions_for(env_id):
        for design, controller, options in ANALYTIC_DESIGNS[env_id]:
            cases.append(Case(f"{design}@{condition.name}", env_id, controller,
                              {**_DESIGN_ENV, **condition.env_kwargs}, {**options, **condition.controller_kwargs},
                              group=design, design=design, condition=condition.name))
        for design, policy in LEARNED_DESIGNS[env_id]:
            spec = POLICIES[policy]
            cases.append(Case(f"{design}@{condition.name}", spec.env_id, f"{spec.algo}+{spec.base}",
                              condition.residual_env_kwargs(spec.env_kwargs), policy_dir=str(POLICY_DIR / policy),
                              group=design, design=design, condition=condition.name))
    arm = env_id.split("/")[1].split("-")[0]
    conditions = ", ".join(c.name for c in conditions_for(env_id))
    designs = ", ".join([d for d, *_ in ANALYTIC_DESIGNS[env_id]] + [d for d, _ in LEARNED_DESIGNS[env_id]])
    return Scenario(name=name, description=(
        f"The designs compared on {arm}: {designs}, under {conditions}; 5 seeded random starts never used in "
        f"training, 10 s; the learned designs are the shipped policies/ (benchmarks/train_designs.py)"),
        cases=tuple(cases), episodes=5, first_seed=DESIGN_FIRST_SEED)


DESIGNS_ELASTIC = _designs("designs-elastic", _E)
DESIGNS_FRICTION = _designs("designs-friction", _F)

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
)

SCENARIOS: dict[str, Scenario] = {s.name: s for s in (DEFAULT, ELASTIC_PAPER, CASCADE_VARIANTS, DISCRETIZATION,
                                                      FRICTION_PAPER, FRICTION_BIGPUSH, FRICTION_SWEEP, *SWEEPS,
                                                      ENVELOPE_FRICTION_MAP, ENVELOPE_ELASTIC_MAP, BASIN,
                                                      DESIGNS_ELASTIC, DESIGNS_FRICTION)}


def get_scenario(name: str) -> Scenario:
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}; available: {', '.join(sorted(SCENARIOS))}")
    return SCENARIOS[name]
