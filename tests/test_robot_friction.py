"""friction-lc at a robot's own friction (baselines/friction.py), and the plant's dry friction
it meets (lc_envs/robots/mjcf.py): the description's friction as the estimate's prior, its
compensation in the constraint space too, and the breakaway force where friction holds the
arm. The arm is ``tests/data/three_link.urdf`` with the friction of the strongly damped arms
of example-robot-data (f_v = 2 N m s/rad, f_c = 1 N m on every joint: 1.3 H_d per period of
the default cycle); each check is paired with the law (or the friction constraint) that
lacks the part it checks, which must fail it."""

from __future__ import annotations

import os
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import lc_envs  # noqa: F401
from baselines import make_controller
from baselines.energy_gate import deficit_gate
from baselines.friction import FrictionCompensatedController
from lc_envs.plants import ARM
from tests.conftest import steps

THREE_LINK = os.path.join(os.path.dirname(__file__), "data", "three_link.urdf")
URDF_FRICTION = 'damping="0.05" friction="0.05"'
#: Paper F's law: π̂(0) = 0, compensation along the nullspace only, no breakaway
PAPER_F = {"friction_prior": "zero", "compensation": "nullspace", "K_b": 0.0}


def _arm(tmp_path_factory, damping: float, friction: float) -> str:
    text = open(THREE_LINK).read()
    assert text.count(URDF_FRICTION) == 3
    path = tmp_path_factory.mktemp("urdf") / "three_link.urdf"
    path.write_text(text.replace(URDF_FRICTION, f'damping="{damping}" friction="{friction}"'))
    return str(path)


@pytest.fixture(scope="module")
def strong(tmp_path_factory) -> str:
    return _arm(tmp_path_factory, 2.0, 1.0)


@pytest.fixture(scope="module")
def viscous(tmp_path_factory) -> str:
    return _arm(tmp_path_factory, 2.0, 0.0)


def make(robot: str, **kwargs) -> gym.Env:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the friction share's warning, checked below
        return gym.make(ARM, robot=robot, **kwargs)


def tail(env, ctrl, seed: int, seconds: float, window: float = 3.0) -> tuple[float, float, np.ndarray]:
    """(energy rmse / H_d, constraint rmse [rad]) over the last ``window`` s of one episode, and
    the deficit gate per tick (on the controller's model energy)."""
    obs, _ = env.reset(seed=seed)
    ctrl.reset(obs)
    h_tilde, x, gate = [], [], []
    for _ in range(steps(env, seconds)):
        u = ctrl.act(obs)
        gate.append(deficit_gate(ctrl.diagnostics()["H"], float(obs[-1])))
        obs, _, _, _, info = env.step(u)
        assert not info["diverged"], info.get("truncation_reason")
        h_tilde.append(info["H_tilde"])
        x.append(np.linalg.norm(info["x"]))
    n = steps(env, window)
    h_d = env.unwrapped.task.schedule(0.0)
    return (float(np.sqrt(np.mean(np.square(h_tilde[-n:])))) / h_d, float(np.sqrt(np.mean(np.square(x[-n:])))),
            np.array(gate))


def sliding_friction(env, timeconst: float | None = None) -> np.ndarray:
    """The plant's dry-friction force while each joint slides (|q̇| > 0.05 rad/s), in units of
    its f_c, on the mean over 0.4 s of square-wave torques of 1.5 f_c on top of gravity
    (``timeconst``: the friction constraint's time constant instead of the plant's)."""
    plant = env.unwrapped
    model, data, dofs, f_c = plant.model, plant.data, plant.link_dofs, plant.coulomb_friction
    if timeconst is not None:
        model.dof_solref[dofs, 0] = timeconst
    env.reset(seed=0)
    phases = np.arange(dofs.size)
    force, qdot = [], []
    for k in range(400):
        data.ctrl[:] = plant.dynamics.gravity(data.qpos[dofs]) + 1.5 * f_c * np.sign(np.sin(2 * np.pi * k / 400 + phases))
        mujoco.mj_step(model, data)
        force.append(data.qfrc_constraint[dofs].copy())
        qdot.append(data.qvel[dofs].copy())
    force, qdot = np.array(force), np.array(qdot)
    sliding = np.abs(qdot) > 0.05
    assert sliding.mean(axis=0).min() > 0.3  # every joint slides, both ways
    share = -force * np.sign(qdot) / f_c
    return np.array([share[sliding[:, j], j].mean() for j in range(dofs.size)])


def test_the_plants_dry_friction_is_the_descriptions_coulomb_friction(strong):
    # f_c sgn(q̇) while sliding, as the URDF states and the prior compensates; at MuJoCo's default
    # time constant (0.02 s) the soft friction constraint lets these links slide against 71-89 % of it
    np.testing.assert_allclose(sliding_friction(make(strong, viscous_friction=0.0)), 1.0, atol=0.02)
    assert sliding_friction(make(strong, viscous_friction=0.0), timeconst=0.02).min() < 0.95


def test_the_estimate_starts_at_the_descriptions_friction(strong):
    env = make(strong)
    described = -np.array([2.0] * 3 + [1.0] * 3)
    np.testing.assert_array_equal(make_controller("friction-lc", env).pi_prior, described)
    # a plant option changes the plant, never the prior; model="plant" is the ideal-model run
    heavier = make(strong, viscous_friction=4.0)
    assert np.all(heavier.unwrapped.viscous_friction == 4.0)
    np.testing.assert_array_equal(make_controller("friction-lc", heavier).pi_prior, described)
    np.testing.assert_array_equal(make_controller("friction-lc", heavier, model="plant").pi_prior[:3], [-4.0] * 3)
    # Paper F's π̂(0) = 0 as an option, any other start through pi_hat0; FrictionArm runs Paper F's
    assert not make_controller("friction-lc", env, friction_prior="zero").pi_prior.any()
    np.testing.assert_array_equal(make_controller("friction-lc", env, pi_hat0=-0.5).pi_prior, [-0.5] * 6)
    paper = make_controller("friction-lc", gym.make("lc_envs/FrictionArm-v0"))
    assert not paper.pi_prior.any() and paper.gains.K_b == 0.0 and paper.gains.compensation == "nullspace"
    with pytest.warns(UserWarning, match=r"friction takes 1.3 H_d per period .*Coulomb 0.56, viscous 0.78"):
        gym.make(ARM, robot=strong)


def test_the_constraint_space_compensation_has_no_nullspace_share(strong, rng):
    """τ(constraint) − τ(nullspace) = τ_n − Nᵀ (Z τ_n), τ_n = −Y(Zᵀ v) min(π̂, 0): its nullspace force
    Z Δτ is zero (the nullspace law is Paper F's), its constraint force J^{+M}ᵀ Δτ that of τ_n.
    Adding τ_n whole, the check's wrong twin, changes the nullspace force."""
    env = make(strong)
    plant = env.unwrapped
    n = len(plant.task.q_bar)
    laws = {mode: make_controller("friction-lc", env, compensation=mode) for mode in ("nullspace", "constraint")}
    for _ in range(5):
        q = plant.task.q_bar + 0.05 * rng.standard_normal(n)
        qdot = rng.standard_normal(n)
        obs = np.concatenate([q, qdot, [plant.task.schedule(0.0)]])
        pi = laws["constraint"].pi_prior * rng.uniform(-0.5, 1.5, 2 * n)  # some entries beyond 0
        torque = {}
        for mode, law in laws.items():
            law.reset(obs)
            law.pi_hat = pi
            torque[mode] = law.act(obs)
        dec = laws["constraint"].task.nullspace.evaluate(q, qdot)
        qdot_n = dec.Z * dec.v
        pi_f = np.minimum(pi, 0.0)  # the dissipative part
        tau_n = -(qdot_n * pi_f[:n] + np.sign(qdot_n) * pi_f[n:])
        delta = torque["constraint"] - torque["nullspace"]
        scale = np.abs(tau_n).max()
        assert abs(dec.Z.dot(delta)) < 1e-12 * scale
        j_plus_m = np.linalg.inv(dec.J_N)[:, :-1]  # J_N⁻¹ = [J^{+M}, Zᵀ]
        np.testing.assert_allclose(j_plus_m.T.dot(delta), j_plus_m.T.dot(tau_n), atol=1e-12 * scale)
        assert abs(dec.Z.dot(tau_n)) > 1e-3 * scale  # τ_n whole would move the nullspace force


@pytest.mark.slow
def test_at_its_own_friction_the_arm_reaches_the_cycle_where_paper_fs_law_does_not(strong):
    env = make(strong, initial_state="random", episode_seconds=8.0)
    ctrl = make_controller("friction-lc", env)
    for seed in (0, 1, 2):
        energy, constraint, _ = tail(env, ctrl, seed, 8.0)
        assert energy <= 0.01 and constraint <= 1e-3, (seed, energy, constraint)
    # Paper F's law lets friction stop the arm from start 2 (H → 0) and leaves the moving
    # joints' friction on x; compensating along the nullspace only leaves the latter
    energy, _, _ = tail(env, make_controller("friction-lc", env, **PAPER_F), 2, 8.0)
    assert energy > 0.5
    _, constraint, _ = tail(env, make_controller("friction-lc", env, compensation="nullspace"), 0, 8.0)
    assert constraint > 2e-3


def test_the_breakaway_starts_an_arm_friction_holds_at_rest(strong):
    """From rest at q̄ (H = 0, no potential force, static friction) the breakaway force brings
    the arm onto the cycle and the deficit gate closes for good within the first second: from
    then on the law is Paper F's. Without it the arm stays at rest."""
    env = make(strong, initial_state="equilibrium", episode_seconds=6.0)
    energy, constraint, gate = tail(env, make_controller("friction-lc", env), 0, 6.0)
    assert energy <= 0.01 and constraint <= 1e-3, (energy, constraint)
    assert gate[0] == 1.0 and not gate[steps(env, 1.0):].any()
    energy, _, gate = tail(env, make_controller("friction-lc", env, K_b=0.0), 0, 2.0)
    assert energy > 0.999 and gate.all()


class LeakingCompensation(FrictionCompensatedController):
    """A wrong twin: the constraint-space compensation τ_n added whole, its nullspace share too."""

    def _act(self, q, qdot, h_d, link_torque):
        n = q.size
        pi_hat = self.pi_hat  # before the tick's update
        tau = super()._act(q, qdot, h_d, link_torque)
        dec = self.task.nullspace.evaluate(q, qdot)
        qdot_n = dec.Z * dec.v
        pi_f = np.minimum(pi_hat, 0.0)
        tau_n = -(qdot_n * pi_f[:n] + np.sign(qdot_n) * pi_f[n:])
        return tau + dec.N * float(dec.Z.dot(tau_n))


@pytest.mark.parametrize(("law", "holds"), [(FrictionCompensatedController, True), (LeakingCompensation, False)])
def test_vn_is_non_increasing_with_the_prior_and_the_constraint_compensation(viscous, law, holds):
    """Paper F's V_n = ½(H̃² + eᵀP⁻¹e), e = π − π̂, with the robot defaults (prior, constraint
    compensation, breakaway) on viscous friction (Y π is then what MuJoCo applies), from rest on
    the submanifold at a quarter of H_d: it falls, with per-step rises second order in the
    period (as for Paper F's law, tests/test_friction_controllers.py). The breakaway keeps it
    so: it acts only below 0.9 H_d and with the motion, where it lowers H̃². Compensating the
    nullspace share twice breaks it."""
    env = make(viscous, episode_seconds=6.0)
    ctrl = law(env)
    assert ctrl.gains.compensation == "constraint" and ctrl.gains.K_b > 0.0
    plant = env.unwrapped
    pi = plant.friction_parameters
    z = plant.task.nullspace.evaluate(plant.task.q_bar, np.zeros(3)).Z
    obs, _ = env.reset(seed=0, options={"q": plant.task.q_bar + 0.05 * z, "qdot": np.zeros(3)})
    ctrl.reset(obs)
    opened = False
    v_n = []
    for _ in range(steps(env, 6.0)):
        u = ctrl.act(obs)
        d = ctrl.diagnostics()
        opened |= deficit_gate(d["H"], float(obs[-1])) > 0.0
        e = pi - d["pi_hat"]
        v_n.append(0.5 * ((d["H"] - obs[-1]) ** 2 + e.dot(e / ctrl.gains.P)))
        obs, *_ = env.step(u)
    v_n = np.array(v_n)
    rises = np.diff(v_n)
    decrease = v_n[0] - v_n[-1]
    dt = env.unwrapped.control_dt
    passed = bool(decrease > 0.9 * v_n[0] and rises.max() < 40.0 * dt**2 and rises[rises > 0].sum() < 0.02 * decrease)
    assert opened and passed is holds, (v_n[0], v_n[-1], rises.max(), rises[rises > 0].sum())
