"""Plant options change the plant alone: a controller's model is the plant's description's.

Every plant option of every plant (masses, a payload, centres of mass, friction, springs,
motors) is set in turn; the plant's own model must then differ from the description's (so
that a leak would show) and every controller's model, springs, motors and set point must be
the description's, bit for bit, unless it asks for the plant (``model="plant"``). The
payload and centre-of-mass edits are checked against an independent computation of the
energy they add.
"""

from __future__ import annotations

import os

import gymnasium as gym
import mujoco
import numpy as np
import pinocchio as pin
import pytest

import lc_envs  # noqa: F401
from baselines import make_controller
from baselines.conditions import CONDITIONS, conditions_for
from lc_envs.mujoco_compat import full_inertia
from lc_envs.plant_edits import as_com_offset, as_payload
from lc_envs.plants import ARM, ELASTIC_ARM, ELASTIC_JOINT_ARM, FRICTION_ARM, SHIPPED_PLANTS

THREE_LINK = os.path.join(os.path.dirname(__file__), "data", "three_link.urdf")
ROBOT = {"robot": THREE_LINK}

PAYLOAD = {"mass": 0.4, "offset": [0.02, 0.0, 0.05]}
#: (plant, its keywords, plant option, a value that changes the plant)
OPTIONS = [
    (FRICTION_ARM, {}, "mass_scale", 1.3),
    (FRICTION_ARM, {}, "payload", PAYLOAD),
    (FRICTION_ARM, {}, "com_offset", [0.0, 0.03, 0.0]),
    (FRICTION_ARM, {}, "viscous_friction", 0.6),
    (ELASTIC_ARM, {}, "link_mass", [5.0, 6.0, 7.0]),
    (ELASTIC_ARM, {}, "link_inertia", 0.3),
    (ELASTIC_ARM, {}, "payload", PAYLOAD),
    (ELASTIC_ARM, {}, "stiffness", 300.0),
    (ELASTIC_ARM, {}, "stiffness_scale", 0.9),
    (ELASTIC_ARM, {}, "motor_inertia_scale", 1.2),
    (ELASTIC_ARM, {}, "motor_inertia", 0.8),
    (ELASTIC_ARM, {}, "link_coulomb_friction", 0.2),
    (ARM, ROBOT, "mass_scale", 1.3),
    (ARM, ROBOT, "payload", PAYLOAD),
    (ELASTIC_JOINT_ARM, ROBOT, "payload", PAYLOAD),
    (ELASTIC_JOINT_ARM, ROBOT, "stiffness_scale", 0.9),
    (ELASTIC_JOINT_ARM, ROBOT, "motor_inertia", 0.05),
]
CONTROLLERS = {FRICTION_ARM: ("friction-lc", "rigid-lc"), ARM: ("friction-lc", "rigid-lc"),
               ELASTIC_ARM: ("elastic-lc", "cascaded"), ELASTIC_JOINT_ARM: ("elastic-lc", "cascaded")}


def _probe(env) -> tuple[np.ndarray, np.ndarray]:
    q = env.task.q_bar + 0.2 * np.sin(np.arange(1.0, len(env.task.q_bar) + 1.0))
    return q, np.cos(np.arange(1.0, len(q) + 1.0))


def _model_terms(model, q, qdot) -> np.ndarray:
    """M(q), C(q, q̇) q̇ and g(q) of a RigidBodyModel, in one array."""
    return np.concatenate([model.mass_matrix(q).ravel(), model.coriolis_matrix(q, qdot).dot(qdot), model.gravity(q)])


def _drive(env) -> np.ndarray:
    """The springs and motors a plant has (empty for a rigid-joint one)."""
    return np.concatenate([getattr(env, "stiffness", []), getattr(env, "motor_inertia", [])])


def _controller_drive(ctrl) -> np.ndarray:
    return np.concatenate([getattr(ctrl, "K", []), getattr(ctrl, "B", [])])


@pytest.mark.parametrize(("env_id", "base", "option", "value"), OPTIONS, ids=[f"{e.split('/')[1]}-{o}" for e, _, o, _ in
                                                                               OPTIONS])
def test_no_plant_option_reaches_a_controller(env_id, base, option, value):
    plant = gym.make(env_id, **base, **{option: value}).unwrapped
    nominal = gym.make(env_id, **base).unwrapped
    assert plant.plant_kwargs == {option: value}
    q, qdot = _probe(nominal)
    # the option changes the plant: a controller that took the plant's model would differ
    changed = (not np.array_equal(_model_terms(plant.dynamics, q, qdot), _model_terms(nominal.dynamics, q, qdot))
               or not np.array_equal(_drive(plant), _drive(nominal))
               or not np.array_equal(plant.model.dof_damping, nominal.model.dof_damping)
               or not np.array_equal(plant.model.dof_frictionloss, nominal.model.dof_frictionloss))
    assert changed, f"{option}={value!r} did not change the plant"
    np.testing.assert_array_equal(_model_terms(plant.nominal.dynamics, q, qdot), _model_terms(nominal.dynamics, q, qdot))
    for name in CONTROLLERS[env_id]:
        ctrl = make_controller(name, plant)
        reference = make_controller(name, nominal)
        np.testing.assert_array_equal(_model_terms(ctrl.model, q, qdot), _model_terms(reference.model, q, qdot))
        np.testing.assert_array_equal(_controller_drive(ctrl), _controller_drive(reference))
        np.testing.assert_array_equal(ctrl.task.q_bar, reference.task.q_bar)
        for gain in ("K_x", "D_x", "K_s", "K_eta"):  # gains designed from inertias: from the description's
            if hasattr(ctrl.gains, gain):
                np.testing.assert_array_equal(getattr(ctrl.gains, gain), getattr(reference.gains, gain))
        if hasattr(ctrl, "eta_d"):
            np.testing.assert_array_equal(ctrl.eta_d, nominal.eta_d)
        # the same task on both sides: the description's H_d, and on Arm-v0 its k_n
        assert plant.task.schedule(0.0) == nominal.task.schedule(0.0)


@pytest.mark.parametrize(("env_id", "base", "option", "value"), OPTIONS, ids=[f"{e.split('/')[1]}-{o}" for e, _, o, _ in
                                                                               OPTIONS])
def test_every_plant_option_reaches_the_simulation(env_id, base, option, value):
    """MuJoCo's joint-space inertia is the plant's own model's (links) and its stated motor
    inertia (rotors): an edit the simulator did not take (a compiled constant left stale) fails."""
    plant = gym.make(env_id, **base, **{option: value}).unwrapped
    data = mujoco.MjData(plant.model)
    q, _ = _probe(plant)
    data.qpos[plant.link_qpos] = q
    mujoco.mj_forward(plant.model, data)
    full = full_inertia(plant.model, data)
    dofs = plant.link_dofs
    np.testing.assert_allclose(full[np.ix_(dofs, dofs)], plant.dynamics.mass_matrix(q), rtol=1e-9, atol=1e-12)
    if hasattr(plant, "rotor_dofs"):
        np.testing.assert_allclose(np.diag(full)[plant.rotor_dofs], plant.motor_inertia, rtol=1e-12)


@pytest.mark.parametrize(("env_id", "base", "option", "value"), [OPTIONS[1], OPTIONS[7], OPTIONS[12]],
                         ids=["FrictionArm-payload", "ElasticArm-stiffness", "Arm-payload"])
def test_model_plant_hands_the_controller_the_exact_plant(env_id, base, option, value):
    plant = gym.make(env_id, **base, **{option: value}).unwrapped
    q, qdot = _probe(plant)
    for name in CONTROLLERS[env_id]:
        ctrl = make_controller(name, plant, model="plant")
        np.testing.assert_array_equal(_model_terms(ctrl.model, q, qdot), _model_terms(plant.dynamics, q, qdot))
        np.testing.assert_array_equal(_controller_drive(ctrl), _drive(plant) if _controller_drive(ctrl).size else [])
        blind = make_controller(name, plant)
        assert not (np.array_equal(_model_terms(blind.model, q, qdot), _model_terms(plant.dynamics, q, qdot))
                    and np.array_equal(_controller_drive(blind), _controller_drive(ctrl)))


def test_residual_features_without_a_base_use_the_description():
    env = gym.make("lc_envs/FrictionArmResidual-v0", base="none", mode="torque", payload=PAYLOAD).unwrapped
    assert env.model_task is env.plant.nominal.task
    assert env.model_task is not env.plant.task


def test_plant_without_plant_options_is_its_own_description():
    env = gym.make(FRICTION_ARM, mass_scale=1.0, payload=None, obs_noise=0.001).unwrapped
    assert env.plant_kwargs == {} and env.nominal is env


def test_every_declared_condition_builds_on_its_plant():
    for declaration in SHIPPED_PLANTS:
        base = ROBOT if declaration.id in (ARM, ELASTIC_JOINT_ARM) else {}
        for condition in conditions_for(declaration.id):
            env = gym.make(declaration.id, **base, **condition.env_kwargs)
            obs, _ = env.reset(seed=0)
            assert np.isfinite(obs).all(), condition.name
    assert all(any(name in p.conditions for p in SHIPPED_PLANTS) for name in CONDITIONS)


# --- the edits, against an independent computation ------------------------------------------

def _point_energy(env, body_joint: int, point: np.ndarray, mass: float, q: np.ndarray, qdot: np.ndarray) -> float:
    """½ m |v_p|² − m g·p [J] of a point mass fixed at ``point`` (the frame of link joint
    ``body_joint``) of the description, from Pinocchio's kinematics of the unedited model."""
    model = env.nominal.dynamics.model
    data = model.createData()
    pin.forwardKinematics(model, data, q, qdot)
    placement = data.oMi[body_joint]
    world = placement.act(point)
    velocity = data.v[body_joint]  # spatial velocity in the joint frame
    v_point = placement.rotation.dot(velocity.linear + np.cross(velocity.angular, point))
    return 0.5 * mass * float(v_point.dot(v_point)) - mass * float(model.gravity.linear.dot(world))


@pytest.mark.parametrize("env_id", [FRICTION_ARM, ELASTIC_ARM])
def test_payload_adds_the_energy_of_a_point_mass(env_id, rng):
    plant = gym.make(env_id, payload=PAYLOAD).unwrapped
    nominal = plant.nominal
    last = nominal.dynamics.nq  # Pinocchio joint index of the last link
    com = nominal.dynamics.model.inertias[last].lever
    point = com + np.asarray(PAYLOAD["offset"])
    for _ in range(3):
        q = nominal.task.q_bar + 0.5 * rng.standard_normal(len(nominal.task.q_bar))
        qdot = rng.standard_normal(len(q))
        added = (plant.dynamics.kinetic_energy(q, qdot) + plant.dynamics.potential_energy(q)
                 - nominal.dynamics.kinetic_energy(q, qdot) - nominal.dynamics.potential_energy(q))
        assert added == pytest.approx(_point_energy(plant, last, point, PAYLOAD["mass"], q, qdot), rel=1e-9, abs=1e-12)
    # a deliberately wrong payload (the mass at the link's centre of mass) must fail the same check
    q = nominal.task.q_bar + 0.5
    qdot = np.ones(len(q))
    wrong = gym.make(env_id, payload={"mass": PAYLOAD["mass"]}).unwrapped
    added = (wrong.dynamics.kinetic_energy(q, qdot) + wrong.dynamics.potential_energy(q)
             - nominal.dynamics.kinetic_energy(q, qdot) - nominal.dynamics.potential_energy(q))
    assert abs(added - _point_energy(plant, last, point, PAYLOAD["mass"], q, qdot)) > 1e-4


def test_com_offset_moves_the_potential_by_the_link_weight(rng):
    shift = np.array([0.0, 0.0, 0.03])
    plant = gym.make(ELASTIC_ARM, com_offset=shift).unwrapped
    nominal = plant.nominal
    last = nominal.dynamics.nq
    mass = nominal.dynamics.link_masses[-1]
    com = nominal.dynamics.model.inertias[last].lever
    for _ in range(3):
        q = nominal.task.q_bar + 0.5 * rng.standard_normal(3)
        data = nominal.dynamics.model.createData()
        pin.forwardKinematics(nominal.dynamics.model, data, q)
        rise = data.oMi[last].rotation.dot(shift)[2]
        gravity = -nominal.dynamics.model.gravity.linear[2]
        delta = plant.dynamics.potential_energy(q) - nominal.dynamics.potential_energy(q)
        assert delta == pytest.approx(mass * gravity * rise, rel=1e-9, abs=1e-12)
        np.testing.assert_allclose(plant.dynamics.mass_matrix(q), plant.dynamics.mass_matrix(q).T)
    assert not np.allclose(plant.dynamics.model.inertias[last].lever, com)


@pytest.mark.parametrize(("value", "match"), [
    ({"offset": [0, 0, 0.1]}, "payload must be a dict"),
    ({"mass": 1.0, "mass_ratio": 0.5}, "payload must be a dict"),
    ({"mass": -1.0}, r"payload\['mass'\]"),
    ({"mass": 1.0, "offset": [0, 0]}, r"payload\['offset'\]"),
    ({"mass": 1.0, "where": "tip"}, "payload must be a dict"),
])
def test_bad_payload_names_the_argument(value, match):
    with pytest.raises(ValueError, match=match):
        as_payload(value)
    with pytest.raises(ValueError, match=match):
        gym.make(FRICTION_ARM, payload=value)


def test_bad_com_offset_names_the_argument():
    with pytest.raises(ValueError, match="com_offset must be"):
        as_com_offset([[0.0, 0.0, 0.0]] * 2, 3)
    with pytest.raises(ValueError, match="com_offset must be"):
        gym.make(ELASTIC_ARM, com_offset=[0.0, 0.0, 5.0])
    np.testing.assert_array_equal(as_com_offset([0.1, 0.0, 0.0], 3)[:2], np.zeros((2, 3)))


def test_a_copied_plant_with_plant_options_continues_like_the_original():
    """Pickle and deepcopy keep the plant's edits and its description (the controllers' model)."""
    import copy
    import pickle

    env = gym.make(ELASTIC_ARM, payload=PAYLOAD, stiffness_scale=0.9, initial_state="random")
    ctrl = make_controller("elastic-lc", env)
    obs, _ = env.reset(seed=4)
    ctrl.reset(obs)
    for _ in range(20):
        obs, *_ = env.step(ctrl.act(obs))
    twins = [(copy.deepcopy(env), copy.deepcopy(ctrl)), pickle.loads(pickle.dumps((env, ctrl)))]
    at_copy = obs.copy()
    reference = []
    for _ in range(30):
        obs, *_ = env.step(ctrl.act(obs))
        reference.append(obs)
    for twin_env, twin_ctrl in twins:
        assert twin_env.unwrapped.plant_kwargs == env.unwrapped.plant_kwargs
        twin_obs = at_copy
        for expected in reference:
            twin_obs, *_ = twin_env.step(twin_ctrl.act(twin_obs))
            np.testing.assert_array_equal(twin_obs, expected)
        np.testing.assert_array_equal(twin_ctrl.K, env.unwrapped.nominal.stiffness)
