"""The shipped plants, declared once (:class:`~lc_envs.registration.Plant`).

- ``lc_envs/ElasticArm-v0``: Paper E's 3-link elastic-joint arm (:mod:`lc_envs.elastic_arm`);
- ``lc_envs/FrictionArm-v0``: Paper F's 6-DoF arm with joint friction (:mod:`lc_envs.friction_arm`).

Each declaration holds the papers' gains of the controllers that apply (keywords of the
gains classes of :mod:`baselines.gains`):

FrictionArm-v0, Paper F Table I ("gains used for one arm"): the table lists six entries per
arm for D_s and K_s, one per joint; the constraint F(27) has five coordinates, x_i for
joints i = 2..6 (joint 1 is the free one), so coordinate x_i takes the entry of joint i and
the first entry is dropped:

    D_s = diag(60, 50, 66, 51, 51) 1/s,   K_s = diag(2.5, 2, 1.5, 1, 1) N m s/rad,
    κ = 30 1/s,  Q_s = 0.07 1/s,  P = diag(10·I₆, 1·I₆) (viscous, Coulomb),  K_H = 5 s/rad².

The rigid controller of Paper F's ref. [5] (``rigid-lc``) has a PD on x instead of the sliding
PID; its defaults are the sliding PID's proportional action without the integral:
f_x = −K_s (ẋ + D_s x), i.e. K_x = K_s D_s, D_x = K_s. On this arm a link-scale error costs
less energy than on ElasticArm (Paper F's potential holds no mass), and the model must move
before friction stops the arm: the model adaptation's threshold is 0.03 here
(:mod:`baselines.adaptation`).

ElasticArm-v0, Paper E Table II: K_x = diag(400 N/m, 400 N m/rad), D_x = diag(36 N s/m,
36 N m s/rad), K_τ = 1600 1/s², D_τ = 64 1/s, K_η = 100 N m/rad, D_η = 16 N m s/rad,
K_H = 0.3 1/J (the table prints s²/(kg m²)).

The cascaded design of Paper E Sec. V uses the rigid law with Table II's K_x, D_x and the
torque-loop gains of Fig. 9 (K_τ = 1e4 1/s², D_τ = 160 1/s; the high-gain case 1e8, 16³).
The paper gives no K_H for it; K_H = 5 s/rad² makes the ideal (perfectly tracked) cascade
reach H_d about as fast as ``elastic-lc`` from the paper start (docs/paper-e.md). Feedforward
``none`` (a PD on the torque error, no derivatives of τ_des) is the variant that the paper's
argument about Fig. 9 implies.

The episode lengths are the papers' (20 s and 30 s at 1 kHz); the residual ids, meant for
learning, default to 10 s episodes with the agent acting every 10 control ticks (1000 agent
steps).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lc_envs.registration import Plant

__all__ = ["ARM", "ARM_PLANT", "ELASTIC_ARM", "ELASTIC_ARM_PLANT", "ELASTIC_JOINT_ARM", "ELASTIC_JOINT_ARM_PLANT",
           "FRICTION_ARM", "FRICTION_ARM_PLANT", "PAPER_PLANTS", "PLANT_IDS", "ROBOT_PLANTS", "SHIPPED_PLANTS"]

_D_S = (60.0, 50.0, 66.0, 51.0, 51.0)
_K_S = (2.5, 2.0, 1.5, 1.0, 1.0)

ELASTIC_ARM_PLANT = Plant(
    id="lc_envs/ElasticArm-v0",
    env_class="lc_envs.elastic_arm:ElasticArmEnv",
    max_episode_steps=20_000,
    controllers={
        "elastic-lc": {"K_x": [400.0, 400.0], "D_x": [36.0, 36.0], "K_tau": 1600.0, "D_tau": 64.0, "K_eta": 100.0,
                       "D_eta": 16.0, "K_H": 0.3, "alpha": 0.0},
        "cascaded": {"K_x": [400.0, 400.0], "D_x": [36.0, 36.0], "K_H": 5.0, "K_tau": 1e4, "D_tau": 160.0,
                     "feedforward": "none"},
    },
    conditions=("nominal", "model-mass-10%", "model-mass+10%", "model-mass+25%", "model-payload", "delay-3",
                "obs-noise", "payload-1.5kg", "com-link3-3cm", "stiffness-10%", "motor-inertia+20%", "link-friction",
                "payload-1.5kg+delay+noise", "payload-0.75kg+delay+noise", "stiffness-10%+delay+noise"),
    residual_base="elastic-lc",
    residual_scale={"motor": 20.0, "link": 5.0},
    constraint_unit="m, rad",
)

#: FrictionArm's adaptation moves fast (threshold 0.03, baselines.adaptation) and keeps to link
#: scales: with a payload in its class it moves the hand's scale instead of the payload, and
#: under the 0.5 kg tool friction-lc+adaptation's energy error is 1.1-1.4x the unadapted
#: law's on every start, with the push 2.5-3.5x that of the link scales alone (docs/designs.md)
_FRICTION_ARM_ADAPTATION = {"adaptation_threshold": 0.03, "adaptation_payload": 0.0}

FRICTION_ARM_PLANT = Plant(
    id="lc_envs/FrictionArm-v0",
    env_class="lc_envs.friction_arm:FrictionArmEnv",
    max_episode_steps=30_000,
    controllers={
        "friction-lc": {"K_H": 5.0, "kappa": 30.0, "Q_s": 0.07, "D_s": _D_S, "K_s": _K_S,
                        "P": [10.0] * 6 + [1.0] * 6, "friction_prior": "zero",
                        **_FRICTION_ARM_ADAPTATION},
        "rigid-lc": {"K_H": 5.0, "K_x": [k * d for k, d in zip(_K_S, _D_S, strict=True)], "D_x": _K_S,
                     **_FRICTION_ARM_ADAPTATION},
    },
    conditions=("nominal", "model-mass+20%", "model-mass+35%", "model-forearm-30%", "delay-3", "obs-noise",
                "friction-x2", "low-energy", "payload-0.5kg", "com-forearm-3cm", "payload-0.5kg+delay+noise"),
    residual_base="friction-lc",
    residual_scale={"motor": 2.0, "link": 2.0},
)

#: rates [1/s] of Arm-v0's default sliding gains: the sliding variable converges at up to
#: K_s / Λx (K_s = ARM_SLIDING_RATE Λ), x at D_s (docs/robots.md)
ARM_SLIDING_RATE = 400.0
ARM_D_S = 80.0


def constraint_inertia(env, model) -> np.ndarray:
    """1 / diag(J M⁻¹ Jᵀ) at the task's q̄ on ``model`` (the controller's) [units of Λx]: each
    constraint coordinate's inertia with the others free (between the extreme eigenvalues of Λx)."""
    q = env.task.q_bar
    _, jac = env.task.constraint.value_jacobian(model, q)
    return 1.0 / np.einsum("ij,ij->i", jac.dot(model.mass_matrix_inverse(q)), jac)


#: friction-lc's breakaway force on Arm-v0, in units of the estimated Coulomb friction along the
#: nullspace: at rest it leaves half the static friction's worth of force to start the arm
ARM_BREAKAWAY = 1.5


def arm_friction_gains(env, model) -> dict[str, Any]:
    """friction-lc on Arm-v0: Paper F's K_H, κ, Q_s and P (rates that do not depend on the
    robot's size at the default amplitude and period), K_s = ARM_SLIDING_RATE ×
    :func:`constraint_inertia` and D_s = ARM_D_S; a robot's description states its friction,
    so the estimate starts there (``friction_prior="description"``, the gains' default),
    compensates it in the constraint space too and breaks the arm away where friction holds it
    (K_b = ARM_BREAKAWAY; docs/robots.md)."""
    n = len(env.task.q_bar)
    return {"K_H": 5.0, "kappa": 30.0, "Q_s": 0.07, "D_s": ARM_D_S,
            "K_s": (ARM_SLIDING_RATE * constraint_inertia(env, model)).tolist(), "P": [10.0] * n + [1.0] * n,
            "compensation": "constraint", "K_b": ARM_BREAKAWAY}


def arm_rigid_gains(env, model) -> dict[str, Any]:
    """rigid-lc on Arm-v0: friction-lc's proportional action, K_x = K_s D_s, D_x = K_s."""
    k_s = ARM_SLIDING_RATE * constraint_inertia(env, model)
    return {"K_H": 5.0, "K_x": (k_s * ARM_D_S).tolist(), "D_x": k_s.tolist()}


ARM_PLANT = Plant(
    id="lc_envs/Arm-v0",
    env_class="lc_envs.robot_arm:RobotArmEnv",
    max_episode_steps=20_000,
    controllers={"friction-lc": arm_friction_gains, "rigid-lc": arm_rigid_gains},
    conditions=("nominal", "model-mass+20%", "delay-3", "obs-noise", "payload-50%", "com-last-2cm",
                "payload-50%+delay+noise"),
    residual_base="friction-lc",
    residual_scale={"motor": 1.0, "link": 1.0},
)

#: ElasticJointArm-v0's constraint-space bandwidth [rad/s] and damping ratio, and its
#: virtual motor's (Paper E's K_x = 400, D_x = 36 and K_η = 100, D_η = 16 at B = 0.6325)
ELASTIC_OMEGA_X, ELASTIC_ZETA_X = 20.0, 0.9
ELASTIC_OMEGA_ETA = 12.6


def _elastic_pd(env, model) -> dict[str, Any]:
    """K_x = ω_x² Λ, D_x = 2 ζ ω_x Λ with Λ = 1/diag(J M⁻¹ Jᵀ) (:func:`constraint_inertia`)."""
    lam = constraint_inertia(env, model)
    return {"K_x": (ELASTIC_OMEGA_X**2 * lam).tolist(), "D_x": (2.0 * ELASTIC_ZETA_X * ELASTIC_OMEGA_X * lam).tolist()}


def arm_elastic_gains(env, model) -> dict[str, Any]:
    """elastic-lc on ElasticJointArm-v0: Paper E's torque loop (K_τ = 1600 1/s², D_τ = 64 1/s),
    the PD on x of :func:`_elastic_pd`, K_η = B ω_η², D_η = 2 ω_η B, and K_H = 0.3 / H_d
    (Paper E's 0.3 1/J at H_d = 1 J)."""
    b = env.motor_inertia
    return {**_elastic_pd(env, model), "K_tau": 1600.0, "D_tau": 64.0, "K_eta": (ELASTIC_OMEGA_ETA**2 * b).tolist(),
            "D_eta": (2.0 * ELASTIC_OMEGA_ETA * b).tolist(), "K_H": 0.3 / env.task.schedule(0.0), "alpha": 0.0}


def arm_cascaded_gains(env, model) -> dict[str, Any]:
    """cascaded on ElasticJointArm-v0: elastic-lc's K_x, D_x, Paper E's Fig. 9 torque loop and
    ElasticArm's K_H = 5 s/rad²."""
    return {**_elastic_pd(env, model), "K_H": 5.0, "K_tau": 1e4, "D_tau": 160.0, "feedforward": "none"}


ELASTIC_JOINT_ARM_PLANT = Plant(
    id="lc_envs/ElasticJointArm-v0",
    env_class="lc_envs.elastic_robot_arm:ElasticRobotArmEnv",
    max_episode_steps=20_000,
    controllers={"elastic-lc": arm_elastic_gains, "cascaded": arm_cascaded_gains},
    conditions=("nominal", "model-mass+10%", "delay-3", "obs-noise", "payload-50%", "com-last-2cm", "stiffness-10%",
                "motor-inertia+20%", "payload-50%+delay+noise"),
    residual_base="elastic-lc",
    residual_scale={"motor": 1.0, "link": 1.0},
)

#: the papers' plants, which the tests, tables and benchmarks run every controller on
PAPER_PLANTS = (ELASTIC_ARM_PLANT, FRICTION_ARM_PLANT)
#: the plants of any robot arm from its URDF (:mod:`lc_envs.robot_arm`, :mod:`lc_envs.elastic_robot_arm`)
ROBOT_PLANTS = (ARM_PLANT, ELASTIC_JOINT_ARM_PLANT)
#: the plants ``import lc_envs`` registers, in the order tables and benchmarks list them
SHIPPED_PLANTS = PAPER_PLANTS + ROBOT_PLANTS
ELASTIC_ARM, FRICTION_ARM = ELASTIC_ARM_PLANT.id, FRICTION_ARM_PLANT.id
ARM, ELASTIC_JOINT_ARM = ARM_PLANT.id, ELASTIC_JOINT_ARM_PLANT.id
#: the ids of the papers' plants
PLANT_IDS = tuple(p.id for p in PAPER_PLANTS)
