"""The model adaptation of baselines.adaptation: the energy balance it rests on, and what it
does in closed loop, each paired with a deliberately wrong variant that must fail."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import lc_envs  # noqa: F401
from baselines import make_controller
from baselines.adaptation import EnergyBalanceEstimator, physically_consistent
from baselines.conditions import get_condition
from lc_envs.robots import collection_root


def _run(env_id: str, controller: str, seed: int, seconds: float, env_kwargs: dict | None = None, **kwargs):
    """(energy error, constraint error) RMS over the last second, and the controller."""
    env = gym.make(env_id, initial_state="random", max_episode_steps=-1, episode_seconds=seconds,
                   **(env_kwargs or {}))
    ctrl = make_controller(controller, env, **kwargs)
    obs, _ = env.reset(seed=seed)
    ctrl.reset(obs)
    h, x = [], []
    for _ in range(int(seconds / env.unwrapped.dt)):
        obs, _, _, _, info = env.step(ctrl.act(obs))
        h.append(info["H_tilde"])
        x.append(np.linalg.norm(info["x"]))
    last = int(1.0 / env.unwrapped.dt)
    return float(np.sqrt(np.mean(np.square(h[-last:])))), float(np.sqrt(np.mean(np.square(x[-last:])))), ctrl


@pytest.mark.parametrize("env_id", ["lc_envs/ElasticArm-v0", "lc_envs/FrictionArm-v0"])
def test_link_energies_add_up_to_the_models_energy(env_id):
    env = gym.make(env_id)
    model = env.unwrapped.dynamics
    est = EnergyBalanceEstimator(model, 1e-3, 10, 2, 0.3, 1e-3, 0.002, friction=False)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, qdot = rng.uniform(-1, 1, model.nq), rng.uniform(-1, 1, model.nq)
        assert est.features(q, qdot)[:est.n].sum() == pytest.approx(
            model.kinetic_energy(q, qdot) + model.potential_energy(q), rel=1e-12)


@pytest.mark.parametrize(("env_id", "controller"), [("lc_envs/ElasticArm-v0", "elastic-lc"),
                                                    ("lc_envs/FrictionArm-v0", "friction-lc")])
def test_the_energy_balance_closes_on_the_plants_parameters(env_id, controller):
    """Along a simulated trajectory, each 0.1 s window's balance Σ θ_i ΔE_i − friction work =
    input work (trapezoids of the measured state, as the estimator takes them) holds at the
    plant's parameters to the discretization, and fails by far more at masses 10 % off: the
    regression the estimator solves has the plant at its solution."""
    env = gym.make(env_id, initial_state="random", max_episode_steps=-1)
    plant, sl = env.unwrapped, env.unwrapped.obs_slices
    elastic = "theta" in sl
    ctrl = make_controller(controller, env)
    est = EnergyBalanceEstimator(ctrl.model, plant.dt, 100, 2, 0.3, 1e-3, 0.002, friction=not elastic)
    obs, _ = env.reset(seed=20001)
    ctrl.reset(obs)
    f_v, f_c = (0.0, 0.0) if elastic else (plant.viscous_friction, plant.coulomb_friction)

    def drive(o, u):
        return plant.stiffness * (o[sl["theta"]] - o[sl["q"]]) if elastic else u

    half = 0.5 * plant.dt
    residuals = {1.0: [], 1.1: []}
    e0, work, friction = est.features(obs[sl["q"]], obs[sl["qdot"]])[:est.n], 0.0, 0.0
    for k in range(1, 3001):
        u = ctrl.act(obs)
        new, *_ = env.step(u)
        v0, v1 = obs[sl["qdot"]], new[sl["qdot"]]
        work += half * (v0.dot(drive(obs, u)) + v1.dot(drive(new, u)))
        friction -= half * f_v * (v0 * v0 + v1 * v1).sum() + f_c * np.abs(new[sl["q"]] - obs[sl["q"]]).sum()
        obs = new
        if k % 100 == 0:
            e1 = est.features(obs[sl["q"]], obs[sl["qdot"]])[:est.n]
            for scale in residuals:
                residuals[scale].append(scale * (e1 - e0).sum() - friction - work)
            e0, work, friction = e1, 0.0, 0.0
    exact, wrong = (np.sqrt(np.mean(np.square(residuals[s]))) for s in (1.0, 1.1))
    assert wrong > 10 * exact


@pytest.mark.parametrize("scale", [0.9, 1.1])
@pytest.mark.slow
def test_adaptation_learns_elastic_lcs_masses_and_removes_both_errors(scale):
    """elastic-lc with its masses scaled by 0.9 or 1.1: every link's mass and first moment in the
    adapted model reach the plant's within 1 % (the last link's shared between its scale and the
    payload), and the energy and constraint errors of the last second fall more than 10x."""
    base = _run("lc_envs/ElasticArm-v0", "elastic-lc", 20001, 8.0, model_mass_scale=scale)
    adapted = _run("lc_envs/ElasticArm-v0", "elastic-lc+adaptation", 20001, 8.0, model_mass_scale=scale)
    plant = gym.make("lc_envs/ElasticArm-v0").unwrapped.dynamics.model
    phi = np.array([plant.inertias[j].toDynamicParameters() for j in range(1, plant.njoints)])
    # the arm moves in the x-z plane: mass, the first moment along the link (z) and I_yy act
    seen = [0, 3, 6]
    np.testing.assert_allclose(adapted[2].adaptation.link_parameters()[:, seen], phi[:, seen], rtol=0.01)
    assert adapted[0] < base[0] / 10 and adapted[1] < base[1] / 10


def test_adaptation_with_the_wrong_sign_of_the_input_work_fails():
    """The control: an estimator that takes the drive's work with the wrong sign (a sign error in
    the balance) must not find the masses, and must not remove the errors."""
    env = gym.make("lc_envs/ElasticArm-v0", initial_state="random", max_episode_steps=-1)
    ctrl = make_controller("elastic-lc+adaptation", env, model_mass_scale=1.1)
    ctrl._drive_torque = lambda parts, command: -ctrl.K * (parts[2] - parts[0])
    obs, _ = env.reset(seed=20001)
    ctrl.reset(obs)
    for _ in range(4000):
        obs, _, _, _, info = env.step(ctrl.act(obs))
    assert np.abs(ctrl.adaptation.link_scale - 1 / 1.1).max() > 0.05


def _dynamic_parameters(env) -> np.ndarray:
    model = env.unwrapped.dynamics.model
    return np.array([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])


@pytest.mark.parametrize("env_id", ["lc_envs/ElasticArm-v0", "lc_envs/FrictionArm-v0"])
def test_the_payload_regressors_give_the_payloads_energy(env_id):
    """The last ten regressors, contracted with the payload's dynamic parameters (plant minus
    description), give the plant's energy minus the description's at any state; the payload's
    parameters with the offset mirrored (a sign error in the lever) do not."""
    condition = {"lc_envs/ElasticArm-v0": "payload-1.5kg", "lc_envs/FrictionArm-v0": "payload-0.5kg"}[env_id]
    kwargs = get_condition(condition).env_kwargs
    plant, nominal = gym.make(env_id, **kwargs), gym.make(env_id)
    mirrored = gym.make(env_id, payload={**kwargs["payload"], "offset": [-c for c in kwargs["payload"]["offset"]]})
    est = EnergyBalanceEstimator(nominal.unwrapped.dynamics, 1e-3, 10, 2, 0.3, 1e-3, 0.002, friction=False,
                                 payload_std=1.0)
    psi = _dynamic_parameters(plant)[-1] - _dynamic_parameters(nominal)[-1]
    psi_mirrored = _dynamic_parameters(mirrored)[-1] - _dynamic_parameters(nominal)[-1]
    assert physically_consistent(_dynamic_parameters(plant)[-1])
    rng = np.random.default_rng(1)
    right, wrong = [], []
    for _ in range(5):
        q, qdot = rng.uniform(-1, 1, est.n), rng.uniform(-1, 1, est.n)
        model = plant.unwrapped.dynamics
        extra = model.kinetic_energy(q, qdot) + model.potential_energy(q) - est.features(q, qdot)[:est.n].sum()
        right.append(est.features(q, qdot)[est.n:].dot(psi) - extra)
        wrong.append(est.features(q, qdot)[est.n:].dot(psi_mirrored) - extra)
        assert abs(right[-1]) < 1e-12 * max(1.0, abs(extra))
    assert np.abs(wrong).max() > 1e-3


def test_physical_consistency_rejects_what_no_body_has():
    """A point mass is a rigid body; a negative mass or an inertia that breaks the triangle
    inequality (I_zz > I_xx + I_yy about the centre of mass) is not."""
    point = np.array([2.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.02, 0.0, 0.0, 0.02])  # 2 kg at x = 0.1 m
    assert physically_consistent(point + np.array([0, 0, 0, 0, 1e-4, 0, 1e-4, 0, 0, 1e-4]))
    assert not physically_consistent(point * np.array([-1, 1, 1, 1, 1, 1, 1, 1, 1, 1]))
    assert not physically_consistent(np.array([1.0, 0, 0, 0, 0.01, 0, 0.01, 0, 0, 0.05]))


@pytest.mark.slow
def test_adaptation_finds_a_payload_on_elastic_arm_where_link_scales_cannot():
    """ElasticArm with 1.5 kg at the last link's tip, the controller's model the description's:
    the adapted last link's mass and first moment along the link come within 2 % of the plant's
    and the energy error of the last second is at most 1/20 of the unadapted law's. The class
    of link scales alone (adaptation_payload=0), which cannot hold the payload, stays at least
    5x further from H_d."""
    kwargs = get_condition("payload-1.5kg").env_kwargs
    base = _run("lc_envs/ElasticArm-v0", "elastic-lc", 20001, 8.0, kwargs)
    adapted = _run("lc_envs/ElasticArm-v0", "elastic-lc+adaptation", 20001, 8.0, kwargs)
    scales_only = _run("lc_envs/ElasticArm-v0", "elastic-lc+adaptation", 20001, 8.0, kwargs, adaptation_payload=0.0)
    phi = _dynamic_parameters(gym.make("lc_envs/ElasticArm-v0", **kwargs))[-1]
    np.testing.assert_allclose(adapted[2].adaptation.link_parameters()[-1, [0, 3]], phi[[0, 3]], rtol=0.02)
    assert adapted[0] < base[0] / 20
    assert scales_only[0] > 5 * adapted[0]


@pytest.mark.parametrize("truth", [1.0, 1.2])
def test_the_fit_test_applies_a_model_only_while_it_predicts_the_balance_better(truth):
    """Windows whose work is the link energies' change at scales ``truth`` plus a part no link
    scale explains (independent of the energies, 0.05 J): at the prior's scales (truth 1) the
    candidate moves only by fitting that part, predicts each next window worse than the prior,
    and the model stays at the prior; at scales 1.2 (inside the class) the candidate predicts
    better and is applied, within 0.05 of the truth. A model other than the prior is applied
    only while its predictions have been the better."""
    env = gym.make("lc_envs/ElasticArm-v0")
    est = EnergyBalanceEstimator(env.unwrapped.dynamics, 1e-3, 10, 2, 0.3, 1e-3, 1.0, friction=False)
    rng = np.random.default_rng(3)
    prior = np.ones(est.n)
    for _ in range(200):
        delta = rng.normal(0.0, 0.1, est.n)
        est._close(delta, float(truth * delta.sum() + rng.normal(0.0, 0.05)), np.zeros(0), np.zeros(0))
        assert np.array_equal(est.applied, prior) or (np.array_equal(est.applied, est.candidate)
                                                      and est.score[0] <= est.score[1])
    if truth == 1.0:
        assert np.abs(est.candidate - 1.0).max() > 0.0 and est.score[0] > est.score[1]
        np.testing.assert_array_equal(est.applied, prior)
    else:
        assert est.score[0] < est.score[1]
        np.testing.assert_allclose(est.link_scale, truth, atol=0.05)


def test_adaptation_on_friction_lc_learns_a_mass_error_and_keeps_the_constraint():
    """friction-lc with masses +20 % on a start where it keeps moving: the estimate of the links
    the cycle moves reaches 1/1.2 within 3 % on average, the energy error falls more than 20x, and the
    constraint error stays that of the sliding-mode law (no worse than 1.25x)."""
    base = _run("lc_envs/FrictionArm-v0", "friction-lc", 20003, 8.0, model_mass_scale=1.2)
    adapted = _run("lc_envs/FrictionArm-v0", "friction-lc+adaptation", 20003, 8.0, model_mass_scale=1.2)
    assert np.mean(adapted[2].adaptation.link_scale[3:]) == pytest.approx(1 / 1.2, rel=0.03)
    assert adapted[0] < base[0] / 20
    assert adapted[1] < 1.25 * max(base[1], 1e-3)


def test_an_adapting_controller_starts_each_episode_from_its_prior_and_restores_its_state():
    env = gym.make("lc_envs/FrictionArm-v0", initial_state="random", max_episode_steps=-1)
    ctrl = make_controller("friction-lc+adaptation", env, model_mass_scale=1.2)
    obs, _ = env.reset(seed=20003)
    ctrl.reset(obs)
    for _ in range(3000):
        obs, *_ = env.step(ctrl.act(obs))
    state = ctrl.state_dict()
    moved = ctrl.adaptation.link_scale
    assert np.abs(moved - 1.0).max() > 0.05
    mass_moved = ctrl.model.link_masses.copy()
    u_next = ctrl.act(obs)
    ctrl.reset(obs)
    np.testing.assert_array_equal(ctrl.adaptation.link_scale, np.ones(6))
    np.testing.assert_allclose(ctrl.model.link_masses, 1.2 * env.unwrapped.dynamics.link_masses)
    ctrl.load_state_dict(state)
    np.testing.assert_array_equal(ctrl.model.link_masses, mass_moved)
    np.testing.assert_array_equal(ctrl.act(obs), u_next)
    # the plant's own model is never touched
    np.testing.assert_array_equal(env.unwrapped.dynamics.link_masses, [1.2, 1.0, 2.0, 1.5, 0.5, 0.5])


def test_adaptation_names_and_options():
    env = gym.make("lc_envs/FrictionArm-v0")
    assert make_controller("friction-lc+adaptation", env).gains.adaptation
    assert not make_controller("friction-lc", env).gains.adaptation
    with pytest.raises(ValueError, match="contradicts"):
        make_controller("friction-lc+adaptation", env, adaptation=False)
    with pytest.raises(ValueError, match="adaptation_window"):
        make_controller("friction-lc+adaptation", env, adaptation_window=0.0)
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("nothing+adaptation", env)


_nested_offers = EnergyBalanceEstimator._offers


def _largest_class_only(self):
    """The test of fit without the nested classes: the whole class's candidate or the prior."""
    offers = _nested_offers(self)
    return [offers[0], offers[0], offers[-1]] if self.payload else offers


def test_the_fit_test_prefers_link_scales_where_a_payload_is_not_needed(monkeypatch):
    """The Panda with its model's masses +20 % (a common scale, inside the link scales' class),
    the payload in the class (the robots' default): the applied model is the offer that has
    predicted the windows best, and that is the link scales' candidate, which brings the energy
    error of the last of 8 s below 0.5 % of H_d (at 6 s the energy is still settling: 0.58 %
    with the breakaway's transient, 0.38 % without). Offering only the whole class's candidate
    (the payload taking part of the last links' error) or the prior stays above 2 %."""
    if collection_root() is None:
        pytest.skip("example-robot-data is not installed")
    env_kwargs = {"robot": "panda"}
    h_d = gym.make("lc_envs/Arm-v0", **env_kwargs).unwrapped.task.schedule(0.0)
    nested = _run("lc_envs/Arm-v0", "friction-lc+adaptation", 20000, 8.0, env_kwargs, model_mass_scale=1.2)
    est = nested[2].adaptation
    assert est.payload and int(np.argmin(est.score)) == 1
    np.testing.assert_array_equal(est.applied, est.candidate_links)
    assert est.score[1] < est.score[0] and est.score[1] < est.score[2]
    assert nested[0] < 0.005 * h_d
    monkeypatch.setattr(EnergyBalanceEstimator, "_offers", _largest_class_only)
    largest = _run("lc_envs/Arm-v0", "friction-lc+adaptation", 20000, 8.0, env_kwargs, model_mass_scale=1.2)
    assert largest[0] > 0.02 * h_d


def _set_point(ctrl) -> tuple[np.ndarray, np.ndarray]:
    """(η_d, the constrained minimum of U(η_d, ·)) an elastic-joint controller regulates about."""
    if ctrl.name.startswith("elastic-lc"):
        return ctrl.eta_d, ctrl.q_bar_d
    return ctrl.task.potential.eta, ctrl.task.q_bar


@pytest.mark.parametrize("holds", ["estimate", "description"])
@pytest.mark.parametrize("controller", ["elastic-lc+adaptation", "cascaded+adaptation"])
def test_an_adapting_elastic_controllers_set_point_holds_the_links_at_q_star(controller, holds, monkeypatch):
    """ElasticArm with the first link's centre of mass 5 cm further along it: an adapting
    elastic-joint controller whose model is the plant's holds the links at q* with that model's
    gravity, so its set point η_d and the centre of its orbit are the plant's own (to 1e-9).
    The control, a set point that keeps the description's gravity torque, misses the plant's
    η_d and centres the orbit off q*, each by more than 1e-3 rad."""
    from baselines.spring_drive import SpringDriveController

    # (a change of the last link alone changes every joint's gravity torque at q* alike, which
    # is normal to this planar arm's Z there: the centre would stay at q* either way)
    env = gym.make("lc_envs/ElasticArm-v0", com_offset=[[0.0, 0.0, 0.05], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    plant = env.unwrapped
    if holds == "description":
        described = plant.nominal.dynamics.gravity(plant.task.q_bar)
        monkeypatch.setattr(SpringDriveController, "_holding_torque", lambda self: described)
    ctrl = make_controller(controller, env)
    obs, _ = env.reset(seed=0)
    ctrl.reset(obs)
    ctrl._set_link_parameters(_dynamic_parameters(env))
    eta_d, q_bar = _set_point(ctrl)
    misses = float(np.abs(eta_d - plant.eta_d).max()), float(np.abs(q_bar - plant.task.q_bar).max())
    if holds == "estimate":
        assert max(misses) < 1e-9
    else:
        assert min(misses) > 1e-3



@pytest.mark.parametrize(("condition", "fits"), [("model-mass+20%", True), ("payload-0.5kg", False)])
def test_the_misfit_says_whether_the_class_explains_the_balance(condition, fits):
    """friction-lc+adaptation on FrictionArm: under a mass error of its class (link scales) the
    candidate predicts each window within the noise its own fit measures, the misfit of order one
    once the estimate has settled; with the 0.5 kg tool beyond the hand, which link scales cannot
    hold, it predicts them far worse than that (the wrong class must fail the test of fit)."""
    c = get_condition(condition)
    env = gym.make("lc_envs/FrictionArm-v0", initial_state="random", max_episode_steps=-1, episode_seconds=6.0,
                   **c.env_kwargs)
    ctrl = make_controller("friction-lc+adaptation", env, **c.controller_kwargs)
    obs, _ = env.reset(seed=20000)
    ctrl.reset(obs)
    assert ctrl.adaptation.misfit == 0.0  # no window yet
    misfits = []
    for tick in range(6000):
        obs, *_ = env.step(ctrl.act(obs))
        if tick % 500 == 499 and tick >= 3000:
            misfits.append(ctrl.adaptation.misfit)
    if fits:
        assert max(misfits) < 14.0, misfits
    else:
        assert min(misfits) > 1e3, misfits
