"""Robot arms from their URDF (``lc_envs/Arm-v0``, ``lc_envs/ElasticJointArm-v0``): the plant
generated from the controllers' nominal model, the cycle reached on it, and the errors a bad
description or spec gives. ``tests/data/three_link.urdf`` needs no robot collection; the
catalogue robots need the ``[robots]`` extra (example-robot-data)."""

from __future__ import annotations

import os
import pickle
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import lc_envs  # noqa: F401
from baselines import make_controller
from lc_envs.plants import ARM, ELASTIC_JOINT_ARM
from lc_envs.robots import CATALOGUE, collection_root, mjcf
from lc_envs.robots.description import ArmDescription

HERE = os.path.dirname(__file__)
THREE_LINK = os.path.join(HERE, "data", "three_link.urdf")
_read_shapes = ArmDescription._read_shapes
needs_collection = pytest.mark.skipif(collection_root() is None, reason="example-robot-data is not installed")


def make(env_id: str, **kwargs) -> gym.Env:
    return gym.make(env_id, max_episode_steps=-1, **kwargs)


def mujoco_dynamics(env, q: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(M, bias) of the plant's link joints at (q, q̇), springs relaxed."""
    m = env.model
    d = mujoco.MjData(m)
    d.qpos[env.link_qpos], d.qvel[env.link_dofs] = q, qdot
    if hasattr(env, "rotor_qpos"):
        d.qpos[env.rotor_qpos] = q
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    dofs = env.link_dofs
    return full[np.ix_(dofs, dofs)], d.qfrc_bias[dofs]


def model_error(env, rng: np.random.Generator) -> float:
    """Largest relative difference of M(q) and C q̇ + g between the plant and the nominal model."""
    worst = 0.0
    for _ in range(3):
        q = env.task.q_bar + 0.3 * rng.standard_normal(len(env.task.q_bar))
        qdot = rng.standard_normal(len(q))
        m_plant, bias_plant = mujoco_dynamics(env, q, qdot)
        model = env.dynamics
        bias_model = model.coriolis_matrix(q, qdot).dot(qdot) + model.gravity(q)
        worst = max(worst, np.abs(m_plant - model.mass_matrix(q)).max() / np.abs(m_plant).max(),
                    np.abs(bias_plant - bias_model).max() / np.abs(bias_plant).max())
    return worst


ROBOT_CASES = [pytest.param(THREE_LINK, id="three_link")] + [
    pytest.param(name, id=name, marks=needs_collection) for name in CATALOGUE]


@pytest.mark.parametrize("robot", ROBOT_CASES)
@pytest.mark.parametrize("env_id", [ARM, ELASTIC_JOINT_ARM])
def test_the_plant_is_the_nominal_model(env_id, robot, rng):
    env = make(env_id, robot=robot).unwrapped
    assert model_error(env, rng) < 1e-12
    # the comparison sees a change far below any model error the designs are tested under
    wrong = make(env_id, robot=robot, **({"mass_scale": [1.0] * (len(env.link_joints) - 1) + [1.0 + 1e-6]}
                                         if env_id == ARM else {})).unwrapped
    if env_id == ARM:
        wrong.dynamics = env.dynamics
        assert model_error(wrong, rng) > 1e-9


def run(env, controller, seed: int, seconds: float) -> tuple[float, float]:
    """(energy rmse / H_d, constraint rmse) over the last 5 s of one episode."""
    obs, _ = env.reset(seed=seed)
    controller.reset(obs)
    h_tilde, x = [], []
    for _ in range(round(seconds / env.unwrapped.dt)):
        obs, _, _, truncated, info = env.step(controller.act(obs))
        assert not info["diverged"], info.get("truncation_reason")
        h_tilde.append(info["H_tilde"])
        x.append(np.linalg.norm(info["x"]))
    window = round(5.0 / env.unwrapped.dt)
    h_d = env.unwrapped.task.schedule(0.0)
    return (float(np.sqrt(np.mean(np.square(h_tilde[-window:])))) / h_d,
            float(np.sqrt(np.mean(np.square(x[-window:])))))


@pytest.mark.parametrize(("env_id", "controller"), [(ARM, "friction-lc"), (ELASTIC_JOINT_ARM, "elastic-lc")])
def test_the_cycle_is_reached_from_random_starts(env_id, controller):
    env = make(env_id, robot=THREE_LINK, initial_state="random", episode_seconds=10.0)
    c = make_controller(controller, env)
    for seed in (0, 1):
        energy, constraint = run(env, c, seed, 10.0)
        assert energy <= 0.01 and constraint <= 1e-3, (seed, energy, constraint)
    # without the energy regulation the arm does not settle on the desired energy
    energy, _ = run(env, make_controller(controller, env, K_H=0.0), 0, 10.0)
    assert energy > 0.05


@needs_collection
def test_the_panda_cycle_and_its_episode_api():
    env = make(ARM, robot="panda", initial_state="random", episode_seconds=8.0)
    check_env(env.unwrapped, skip_render_check=True)
    energy, constraint = run(env, make_controller("friction-lc", env), 3, 8.0)
    assert energy <= 0.01 and constraint <= 1e-3


@needs_collection
def test_every_case_of_the_robots_scenario_builds_with_its_default_gains():
    from eval.scenarios import get_scenario

    scenario = get_scenario("robots")
    assert {c.env_kwargs["robot"] for c in scenario.cases} == set(CATALOGUE)
    for case in scenario.cases:
        env = make(case.env_id, **case.env_kwargs)
        controller = make_controller(case.controller, env)
        obs, _ = env.reset(seed=0)
        controller.reset(obs)
        action = controller.act(obs)  # the plant clips it to the torque limits
        assert action.shape == env.action_space.shape and np.all(np.isfinite(action))


def test_the_elastic_variant_passes_the_env_checker():
    env = make(ELASTIC_JOINT_ARM, robot=THREE_LINK)
    check_env(env.unwrapped, skip_render_check=True)
    n = 3
    assert env.observation_space.shape == (4 * n + 1,) and env.action_space.shape == (n,)


@pytest.mark.parametrize("env_id", ["lc_envs/ArmResidual-v0", "lc_envs/ElasticJointArmResidual-v0"])
def test_the_residual_environments_of_a_urdf_robot(env_id):
    env = make(env_id, robot=THREE_LINK)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.action_space.shape == (3,)
    # a = 0 is the base controller: the cycle's energy is kept
    obs, _ = env.reset(seed=0)
    for _ in range(200):
        obs, _, _, _, info = env.step(np.zeros(3, dtype=np.float32))
    assert abs(info["H_tilde"]) < 0.05 * info["H_d"]


def test_robot_gains_come_from_the_controllers_own_model():
    # under a model error the gains are designed on the inertias the controller believes in:
    # Λ = 1/diag(J M⁻¹ Jᵀ) scales with a uniform mass scale, and so does K_s
    env = make(ARM, robot=THREE_LINK)
    nominal = make_controller("friction-lc", env).gains.K_s
    heavier = make_controller("friction-lc", env, model_mass_scale=1.2).gains.K_s
    np.testing.assert_allclose(heavier, 1.2 * nominal, rtol=1e-12)
    with pytest.raises(ValueError, match="model_mass_scale"):
        make_controller("friction-lc", env, model_mass_scale=-1.0)


def test_defaults_follow_the_robot():
    env = make(ARM, robot=THREE_LINK).unwrapped
    assert env.link_joints == ("j1", "j2", "j3")  # the prismatic finger is locked
    np.testing.assert_array_equal(env.torque_limit, [60.0, 40.0, 20.0])  # URDF effort
    np.testing.assert_array_equal(env.viscous_friction, [0.05] * 3)  # URDF damping
    task = env.task
    z = task.nullspace.evaluate(task.q_bar, np.zeros(3)).Z
    period = 2.0 * np.pi / np.sqrt(env.config.k_n / float(z.dot(env.dynamics.mass_matrix(task.q_bar)).dot(z)))
    assert period == pytest.approx(0.5)
    assert env.config.H_d == pytest.approx(0.5 * env.config.k_n * 0.1**2)


def test_locked_joints_and_a_joint_selection_change_the_model():
    base = make(ARM, robot=THREE_LINK).unwrapped
    bent = make(ARM, robot=THREE_LINK, joints=["j1", "j2"], locked={"j3": 1.0}).unwrapped
    assert bent.link_joints == ("j1", "j2")
    # j3 bent carries link3 off the j2 axis: the second link's centre of mass moves
    assert not np.allclose(base.dynamics.model.inertias[2].lever, bent.dynamics.model.inertias[2].lever)


def test_meshes_resolve_or_fall_back_to_capsules(tmp_path):
    env = make(ARM, robot=THREE_LINK).unwrapped
    assert env.model.nmesh == 1  # tetra.stl through package://, the missing one drawn as a capsule
    bad = tmp_path / "data"
    (bad / "meshes").mkdir(parents=True)
    (bad / "meshes" / "tetra.stl").write_text("solid nothing\nendsolid nothing\n")  # MuJoCo refuses it
    urdf = bad / "three_link.urdf"
    urdf.write_text(open(THREE_LINK).read())
    with pytest.warns(UserWarning, match="drawing capsules"):
        fallback = make(ARM, robot=str(urdf)).unwrapped
    assert fallback.model.nmesh == 0


@needs_collection
def test_a_robot_with_collada_visuals_is_drawn_with_its_collision_meshes(monkeypatch):
    """The Panda's visual meshes are Collada, which MuJoCo cannot read: every body, the fixed
    base included, is drawn with its STL collision meshes, none as capsules; the floor is at the
    base's foot (z = 0); the elastic variant's rotors are hidden (geom group 3). Without the
    collision meshes the links fall back to capsules and the base is not drawn."""
    for env_id in (ARM, ELASTIC_JOINT_ARM):
        env = make(env_id, robot="panda").unwrapped
        model = env.model
        meshes = model.geom_type == mujoco.mjtGeom.mjGEOM_MESH
        drawn_bodies = set(model.geom_bodyid[meshes])
        links = {model.body(name).id for name in env.arm.link_names}
        assert {0} | links <= drawn_bodies
        assert not np.any(model.geom_type == mujoco.mjtGeom.mjGEOM_CAPSULE)
        assert model.geom("floor").pos[2] == 0.0
        rotors = [model.body(mjcf.rotor_joint(j)).id for j in env.link_joints] if env_id == ELASTIC_JOINT_ARM else []
        assert len(rotors) == (7 if env_id == ELASTIC_JOINT_ARM else 0)
        assert all(model.geom_group[model.geom_bodyid == b].min() == mjcf.ROTOR_GROUP for b in rotors)
    monkeypatch.setattr(ArmDescription, "_read_shapes", lambda self, root, element: (
        () if element == "collision" else _read_shapes(self, root, element)))
    model = make(ARM, robot="panda").unwrapped.model
    assert np.any(model.geom_type == mujoco.mjtGeom.mjGEOM_CAPSULE) and 0 not in set(model.geom_bodyid[
        model.geom_type == mujoco.mjtGeom.mjGEOM_MESH])


def test_a_copy_continues_like_the_original():
    env = make(ELASTIC_JOINT_ARM, robot=THREE_LINK, initial_state="random")
    c = make_controller("elastic-lc", env)
    obs, _ = env.reset(seed=4)
    c.reset(obs)
    for _ in range(50):
        obs, *_ = env.step(c.act(obs))
    twin_env, twin_c = pickle.loads(pickle.dumps((env, c)))
    a, b = obs.copy(), obs.copy()
    for _ in range(50):
        a, *_ = env.step(c.act(a))
        b, *_ = twin_env.step(twin_c.act(b))
    np.testing.assert_array_equal(a, b)


def test_a_frame_spec_gives_exact_jacobians(rng):
    spec = [{"position": "tool", "axis": "z"}, {"orientation": "tool", "axis": [0.0, 1.0, 0.2], "frame_axis": "x"}]
    env = make(ARM, robot=THREE_LINK, constraint=spec, q_d=[0.3, -0.6, 0.4]).unwrapped
    constraint, model = env.task.constraint, env.dynamics
    assert not constraint.constant_jacobian
    np.testing.assert_allclose(constraint.value(model, env.task.q_bar), 0.0, atol=1e-12)
    h = 1e-6
    for _ in range(3):
        q = env.task.q_bar + 0.2 * rng.standard_normal(3)
        qdot = rng.standard_normal(3)
        x, jac, jac_dot = constraint.evaluate(model, q, qdot)
        fd_jac = np.column_stack([(constraint.value(model, q + h * e) - constraint.value(model, q - h * e)) / (2 * h)
                                  for e in np.eye(3)])
        ahead, behind = constraint.value_jacobian(model, q + h * qdot)[1], constraint.value_jacobian(model, q - h * qdot)[1]
        fd_jac_dot = (ahead - behind) / (2 * h)
        np.testing.assert_allclose(jac, fd_jac, atol=1e-7)
        np.testing.assert_allclose(jac_dot, fd_jac_dot, atol=1e-6)
        assert np.abs(jac_dot).max() > 1e-3  # a moving arm: J̇ is not the zero of a joint spec


def test_a_spec_singular_at_q_d_is_refused():
    # straight up, the tool's height does not change to first order
    with pytest.raises(ValueError, match=r"constraint\[0\].*adds no independent coordinate"):
        make(ARM, robot=THREE_LINK, constraint=[{"position": "tool", "axis": "z"}, {"joints": {"j2": 1.0}}])


def test_the_default_spec_is_paper_f_coupling():
    env = make(ARM, robot=THREE_LINK).unwrapped
    np.testing.assert_array_equal(env.task.constraint.A, [[-1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


# --- bad input: each names what is wrong ------------------------------------------------------

def urdf_variant(tmp_path, old: str, new: str) -> str:
    text = open(THREE_LINK).read()
    assert old in text
    path = tmp_path / "variant.urdf"
    path.write_text(text.replace(old, new))
    return str(path)


@pytest.mark.parametrize(("old", "new", "kwargs", "message"), [
    ('<joint name="mount" type="fixed">', '<joint name="mount" type="floating">', {}, "floating base"),
    ('<joint name="j1" type="revolute">', '<joint name="j1" type="continuous">', {"joints": ["j1", "j2", "j3"]},
     "'j1' is a continuous joint"),
    ("", "", {"joints": ["j1", "finger"]}, "'finger' is a PX joint"),
    ("", "", {"joints": ["j1", "elbow"]}, "no joint 'elbow'"),
    ("", "", {"joints": ["j2", "j1"]}, "base to tip"),
    ("", "", {"locked": {"j2": 0.1}, "joints": ["j1", "j2"]}, "among the moving joints"),
    ('<mass value="1.5"/>', '<mass value="0.0"/>', {}, "link 'link2'"),
    ('<child link="link2"/>', '<child link="link1"/>', {}, "not a URDF tree"),
    ("", "", {"constraint": [{"coupling": {"free": "j1"}}, {"joints": {"j2": 1.0}}]}, "3 coordinate"),
    ("", "", {"constraint": [{"joints": {"j2": 1.0}}, {"joints": {"j2": 2.0}}]}, r"constraint\[1\]"),
    ("", "", {"constraint": [{"position": "hand"}, {"joints": {"j2": 1.0}}]}, "no frame 'hand'"),
    ("", "", {"constraint": [{"position": "tool", "axis": "w"}, {"joints": {"j2": 1.0}}]}, "axis"),
    ("", "", {"torque_limit": [0.1, 40.0, 20.0]}, "joint 'j1' needs"),
    ("", "", {"q_d": [0.0, 3.0, 0.0]}, "outside the limits of joint 'j2'"),
    ("", "", {"robot": "no_such_robot"}, "catalogue name"),
    ('<limit lower="-2.5" upper="2.5" effort="40"', '<limit lower="2.5" upper="-2.5" effort="40"', {},
     "joint 'j2' .* lower must be below upper"),
    ('<child link="link3"/><origin xyz="0 0 0.3"', '<child link="link3"/><mimic joint="j2"/><origin xyz="0 0 0.3"', {},
     "'j3' mimics 'j2'"),
    ("", "", {"locked": {"finger": 0.5}, "joints": ["j1", "j2", "j3"]}, r"locked\['finger'\] = 0.5 is outside"),
])
def test_bad_descriptions_and_specs_name_the_fault(tmp_path, old, new, kwargs, message):
    robot = urdf_variant(tmp_path, old, new) if old else THREE_LINK
    kwargs = {"robot": robot, **kwargs}
    if message == "joint 'j1' needs":  # gravity needs a bent arm
        kwargs["q_d"] = [1.0, 0.0, 0.0]
    with pytest.raises(ValueError, match=message):
        make(ARM, **kwargs)


def test_a_start_beyond_the_hard_stops_is_refused_and_a_random_one_starts_at_them():
    env = make(ARM, robot=THREE_LINK)
    with pytest.raises(ValueError, match=r"options\['q'\]: entry 1 \(3\) is beyond its joint's hard stops \[-2.5, 2.5\]"):
        env.reset(options={"q": [0.0, 3.0, 0.0]})
    wide = make(ARM, robot=THREE_LINK, reset_noise_scale=20.0)
    for seed in range(5):
        q = wide.reset(seed=seed)[0][:3]
        assert np.all(np.abs(q) <= 2.5)


def test_a_revolute_joint_without_a_range_has_no_limits(tmp_path):
    robot = urdf_variant(tmp_path, '<limit lower="-2.5" upper="2.5" effort="60"', '<limit effort="60"')
    env = make(ARM, robot=robot).unwrapped
    assert env.arm.lower[0] == -np.inf and env.arm.upper[0] == np.inf
    assert not env.model.jnt_limited[0] and env.model.jnt_limited[1]


def test_a_pose_near_a_limit_and_a_stiff_damping_warn():
    with pytest.warns(UserWarning, match="joint 'j2' sits 0.1 rad from its limit"):
        make(ARM, robot=THREE_LINK, q_d=[0.0, 2.4, 0.0])
    with pytest.warns(UserWarning, match="viscous_friction: the arm's viscous friction damps it at .* mostly joint 'j3'"):
        make(ARM, robot=THREE_LINK, viscous_friction=[0.05, 0.05, 50.0])


def test_the_damping_warning_reads_the_arms_fastest_mode():
    # viscous friction at half the per-joint limit on every joint (f_v,i / M_ii physics_dt = 0.5):
    # joint by joint RK4 would integrate it, but the coupled links' fastest mode of M⁻¹ diag(f_v)
    # is 19 times faster, and the plant diverges within milliseconds, as the warning says
    plant = make(ARM, robot=THREE_LINK).unwrapped
    inertia = np.diag(plant.dynamics.mass_matrix(plant.task.q_bar))
    viscous = (0.5 / plant.model.opt.timestep * inertia).tolist()
    with pytest.warns(UserWarning, match=r"damps it at 9\.[34]\de\+03 1/s"):
        env = gym.make(ARM, robot=THREE_LINK, viscous_friction=viscous, coulomb_friction=0.0)
    fine = make(ARM, robot=THREE_LINK, viscous_friction=viscous, coulomb_friction=0.0, physics_dt=1e-4)
    for e, diverges in ((env, True), (fine, False)):
        obs, _ = e.reset(seed=0)
        for _ in range(100):
            obs, _, _, truncated, info = e.step(e.unwrapped.dynamics.gravity(obs[:3]).astype(np.float32))
            if truncated:
                break
        assert info["diverged"] == diverges


def test_the_default_oscillation_fits_the_motors():
    free = make(ARM, robot=THREE_LINK).unwrapped
    weak = make(ARM, robot=THREE_LINK, torque_limit=[60.0, 5.0, 20.0]).unwrapped
    z = free.task.nullspace.evaluate(free.task.q_bar, np.zeros(3)).Z
    lam_n = float(z.dot(free.dynamics.mass_matrix(free.task.q_bar)).dot(z))
    assert free.config.k_n == pytest.approx(lam_n * (4.0 * np.pi) ** 2)  # a period of 0.5 s
    # joint 2 follows joint 1 (the default spec): its weak motor sets a slower oscillation whose
    # restoring torque takes three quarters of what gravity leaves it
    spare = weak.torque_limit - np.abs(weak.dynamics.gravity(weak.task.q_bar))
    needed = weak.config.k_n * 0.1 * np.abs(z)
    assert weak.config.k_n < free.config.k_n
    assert np.max(needed / spare) == pytest.approx(0.75)


def test_a_catalogue_robot_without_the_collection_says_how_to_get_it(monkeypatch):
    from lc_envs.robots import catalogue

    monkeypatch.setattr(catalogue, "collection_root", lambda: None)
    with pytest.raises(ValueError, match=r"lc-envs\[robots\]"):
        catalogue.resolve_robot("panda")


def test_rendering_a_frame():
    env = make(ARM, robot=THREE_LINK, render_mode="rgb_array", width=64, height=64)
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        frame = env.render()
    assert frame.shape == (64, 64, 3) and frame.std() > 0
