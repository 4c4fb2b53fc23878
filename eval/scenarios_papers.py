"""The scenarios that reproduce the papers' simulations: Paper F Sec. IV (``friction-paper``,
``friction-bigpush``, ``friction-sweep``) and Paper E Sec. V (``elastic-paper``,
``cascade-variants``, ``discretization``)."""

from __future__ import annotations

from eval.case import Case, Scenario, Sweep
from eval.expectations import Expectation, Value
from lc_envs.plants import ELASTIC_ARM, FRICTION_ARM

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
