"""The scenario ``robots``: the analytic controllers on every catalogue robot (:mod:`lc_envs.robots`).

Each robot of the catalogue runs Paper F's design (``friction-lc`` on ``lc_envs/Arm-v0``, with
the robot's joint friction) and Paper E's (``elastic-lc`` on ``lc_envs/ElasticJointArm-v0``,
series-elastic joints) from five seeded random starts at the defaults that follow from the
robot (q_d, the Paper F (27) coupling, k_n, H_d, the gains: :mod:`lc_envs.robot_arm`,
:mod:`lc_envs.plants`). The figure of each case shows H with H_d, ‖x‖ and the arm at the end of
its first episode; ``--video`` writes the episode. Needs the ``[robots]`` extra.
"""

from __future__ import annotations

from eval.case import Case, Scenario
from eval.expectations import Expectation, Value
from lc_envs.plants import ARM, ELASTIC_JOINT_ARM
from lc_envs.robots import CATALOGUE

__all__ = ["ROBOTS"]

ROBOT_ENV = {"initial_state": "random", "episode_seconds": 20.0}
#: the designs each robot runs: (case suffix, plant id, controller)
ROBOT_DESIGNS = (("friction", ARM, "friction-lc"), ("elastic", ELASTIC_JOINT_ARM, "elastic-lc"))

_CASES = tuple(Case(f"{robot}-{suffix}", env_id, controller, {"robot": robot, **ROBOT_ENV}, group=robot)
               for robot in CATALOGUE for suffix, env_id, controller in ROBOT_DESIGNS)

ROBOTS = Scenario(
    name="robots",
    description=(
        "Every catalogue robot (example-robot-data: " + ", ".join(CATALOGUE) + ") with friction-lc on "
        "lc_envs/Arm-v0 and elastic-lc on lc_envs/ElasticJointArm-v0, 20 s from seeded random starts at the "
        "defaults that follow from the robot; final window 16-20 s"
    ),
    cases=_CASES,
    episodes=5,
    expectations=tuple(
        expectation for case in _CASES for expectation in (
            # H_final_mean stands for H_d: within 5 % of it where the cycle is reached (cycle_reached)
            Expectation(Value(case.name, "energy_rmse"), "<=", Value(case.name, "H_final_mean"), factor=0.01,
                        source="1 % of H"),
            Expectation(Value(case.name, "constraint_rmse"), "<=", 1e-3),
            Expectation(Value(case.name, "cycle_reached"), ">=", 1.0, source="every start"),
        )
    ),
    robot_figures=True,
)
