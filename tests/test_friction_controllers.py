"""Paper F's controllers checked against their theory along simulated trajectories."""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

from baselines import make_controller
from baselines.friction import FrictionCompensatedController
from tests.conftest import steps

F = "lc_envs/FrictionArm-v0"


def _on_submanifold(env, s=0.1):
    base = env.unwrapped
    z = base.task.nullspace.evaluate(base.task.q_bar, np.zeros(6)).Z
    return {"q": base.task.q_bar + s * z, "qdot": np.zeros(6)}


@dataclass
class Trace:
    """Per control tick, with the controller state before its update: V_n = ½(H̃² + eᵀP⁻¹e) and
    max |s̃| (friction-lc only), ‖x‖, ‖ẋ‖ and H after the step, σ and π̂."""

    V_n: np.ndarray
    s_tilde: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    H: np.ndarray
    sigma: np.ndarray
    pi_hat: np.ndarray


def _run(env, ctrl, options=None, seconds=None) -> Trace:
    plant = env.unwrapped
    obs, _ = env.reset(seed=0, options=options)
    ctrl.reset(obs)
    pi = plant.friction_parameters
    rows = {name: [] for name in Trace.__dataclass_fields__}
    for _ in range(steps(env, seconds or plant.config.episode_seconds)):
        u = ctrl.act(obs)
        d = ctrl.diagnostics()
        if "pi_hat" in d:  # friction-lc
            e = pi - d["pi_hat"]
            rows["V_n"].append(0.5 * ((d["H"] - obs[-1]) ** 2 + e @ (e / ctrl.gains.P)))
            rows["s_tilde"].append(np.abs(d["s_tilde"]).max())
            rows["sigma"].append(d["sigma"])
            rows["pi_hat"].append(d["pi_hat"])
        obs, _, _, truncated, info = env.step(u)
        rows["x"].append(np.linalg.norm(info["x"]))
        rows["xdot"].append(np.linalg.norm(info["xdot"]))
        rows["H"].append(info["H"])
        if truncated:
            break
    return Trace(**{name: np.array(values) for name, values in rows.items()})


@pytest.mark.parametrize("dt", [1e-3, 5e-4])
def test_lyapunov_function_vn_is_non_increasing(dt):
    """V_n = ½(H̃² + eᵀP⁻¹e), e = π − π̂, on the submanifold: V̇_n = −K_H v² H̃² ≤ 0.

    Viscous friction only (Y π is then exactly what MuJoCo applies). The arm leaves the
    submanifold slightly (the sliding PID does not cancel the friction projected on x), so
    V_n may rise by rounding-size amounts; those shrink with the control period.
    """
    env = gym.make(F, control_dt=dt, physics_dt=dt, coulomb_friction=0.0, episode_seconds=6.0)
    ctrl = make_controller("friction-lc", env)
    v = _run(env, ctrl, _on_submanifold(env)).V_n
    dv = np.diff(v)
    decrease = v[0] - v[-1]
    assert decrease > 0.1 * v[0]
    assert dv.max() < 40.0 * dt**2  # per-step rises are second order in the period
    assert dv[dv > 0].sum() < 0.02 * decrease


def test_flipped_adaptation_sign_makes_vn_grow():
    """The V_n check above can fail: with the update sign flipped, V_n increases."""

    class Flipped(FrictionCompensatedController):
        def act(self, obs):
            before = self.pi_hat.copy()
            tau = super().act(obs)
            self.pi_hat = 2.0 * before - self.pi_hat  # π̂̇ = −P Yᵀ Zᵀ H̃ v
            return tau

    env = gym.make(F, coulomb_friction=0.0, episode_seconds=6.0)
    ctrl = Flipped(env)
    v = _run(env, ctrl, _on_submanifold(env)).V_n
    assert v[-1] > 1.5 * v[0]


def test_compensation_reaches_h_d_and_the_rigid_law_does_not():
    """Paper F Figs. 6-8 with the default plant friction."""
    env = gym.make(F, episode_seconds=20.0)
    h = _run(env, make_controller("friction-lc", env)).H
    assert abs(h[-steps(env, 4.0):].mean() - 0.2) < 0.005
    env = gym.make(F, episode_seconds=20.0)
    assert _run(env, make_controller("rigid-lc", env)).H[-steps(env, 4.0):].mean() < 0.05


def test_adaptation_learns_dissipation_and_settles():
    env = gym.make(F, episode_seconds=20.0)
    pi_hat = _run(env, make_controller("friction-lc", env)).pi_hat
    # the moving joints' estimates became dissipative (π̂ < 0): the elbow carries most of the motion
    assert pi_hat[-1, 3] < -0.1 and pi_hat[-1, 9] < -0.01
    # π̂ settles: its change over the last 5 s is small against its value
    assert np.abs(pi_hat[-1] - pi_hat[-steps(env, 5.0)]).max() < 0.05 * np.abs(pi_hat[-1]).max()


def test_sliding_mode_is_reached_and_kept_when_q_s_dominates():
    """Paper F (21): s̃ᵀṡ̃ ≤ −μ|s̃| needs Q_s > |ṡ_r|. With a Q_s that satisfies it, s̃ stays
    within the chattering band of the sampled sgn (O(Q_s Δt)), σ settles, x, ẋ → 0.

    (Table I's Q_s = 0.07 1/s is below |ṡ_r| on this plant with friction, so there s̃ is not
    held at zero; README, friction-paper.)
    """
    for dt in (1e-3, 5e-4):
        q_s = 5.0
        env = gym.make(F, control_dt=dt, physics_dt=dt, coulomb_friction=0.0, episode_seconds=6.0)
        trace = _run(env, make_controller("friction-lc", env, Q_s=q_s))
        late = steps(env, 2.0)
        assert trace.s_tilde[late:].max() < 3.0 * q_s * dt
        assert trace.x[-1] < 1e-3 * trace.x[0]
        # ẋ = s − D_s x with s = s_d + s̃ → 0: ẋ stays within the chattering band of s̃
        assert trace.xdot[late:].max() < 3.0 * q_s * dt * np.sqrt(5)
        sigma = trace.sigma
        assert np.abs(sigma[-1] - sigma[-steps(env, 1.0)]).max() < 0.05 * np.abs(sigma[-1]).max() + 5 * dt


def test_frictionless_sliding_variable_stays_at_zero_up_to_sampling():
    """Without friction J^{+M}ᵀYπ = 0: from s̃(t0) = 0, σ(t0) = 0 the continuous closed loop keeps
    s_r = s̃ = 0. Sampled, s̃ leaves zero by O(Δt) in the initial transient: halving Δt halves it."""
    peaks = []
    for dt in (1e-3, 5e-4):
        env = gym.make(F, control_dt=dt, physics_dt=dt, coulomb_friction=0.0, viscous_friction=0.0,
                       episode_seconds=3.0)
        trace = _run(env, make_controller("friction-lc", env))
        peaks.append(trace.s_tilde.max())
        assert trace.s_tilde.max() < 50.0 * dt and trace.s_tilde[-1] < 0.05 * dt
        assert trace.x[-1] < 1e-5  # x → 0
    assert peaks[0] / peaks[1] > 1.7


@pytest.mark.parametrize("dt", [1e-3, 5e-4])
def test_rigid_law_regulates_energy_on_a_frictionless_plant(dt):
    """H → H_d; the sampled-data (zero-order hold) offset is first order in Δt."""
    env = gym.make(F, control_dt=dt, physics_dt=dt, coulomb_friction=0.0, viscous_friction=0.0, episode_seconds=15.0)
    trace = _run(env, make_controller("rigid-lc", env))
    offset = abs(trace.H[-steps(env, 3.0):].mean() - 0.2)
    assert offset < 5.0 * dt  # measured: 0.0038 J at 1 ms, 0.0019 J at 0.5 ms
    assert trace.x[-1] < 1e-4


def test_projection_keeps_estimates_dissipative_after_a_big_push():
    push = [{"time": 5.0, "site": "palm", "impulse": [0.0, 0.0, 2.0]}]
    results = {}
    for projection in (False, True):
        env = gym.make(F, episode_seconds=20.0, pushes=push)
        ctrl = make_controller("friction-lc", env, projection=projection)
        trace = _run(env, ctrl)
        results[projection] = (trace.H[-steps(env, 3.0):].mean(), trace.pi_hat[-1])
    assert results[True][0] == pytest.approx(0.2, abs=0.01)
    assert np.all(results[True][1] <= 0.0)
    assert results[False][0] < 0.05  # the pure law learns "negative friction" and stops


def test_registry_and_gain_validation():
    env = gym.make(F)
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("pid", env)
    with pytest.raises(TypeError, match="'K_q'"):
        make_controller("rigid-lc", env, K_q=1.0)
    with pytest.raises(ValueError, match="K_H"):
        make_controller("rigid-lc", env, K_H=-1.0)
    with pytest.raises(ValueError, match="kappa"):
        make_controller("friction-lc", env, kappa=0.0)
    with pytest.raises(ValueError, match="D_s"):
        make_controller("friction-lc", env, D_s=[1.0, 2.0])
    with pytest.raises(ValueError, match="K_x must be symmetric positive definite"):
        make_controller("rigid-lc", env, K_x=-np.eye(5))
    with pytest.raises(ValueError, match="does not apply"):
        make_controller("friction-lc", gym.make("lc_envs/ElasticArm-v0"))


def test_perturbed_controller_model():
    env = gym.make(F)
    ctrl = make_controller("friction-lc", env, model_mass_scale=1.2)
    np.testing.assert_allclose(ctrl.model.link_masses, 1.2 * env.unwrapped.dynamics.link_masses)
    assert env.unwrapped.dynamics.link_masses[0] == pytest.approx(1.2)


def test_sb3_evaluate_policy_accepts_the_controller():
    env = Monitor(gym.make(F, episode_seconds=0.5))
    ctrl = make_controller("friction-lc", env)
    mean, std = evaluate_policy(ctrl, env, n_eval_episodes=2, deterministic=True)
    assert np.isfinite(mean) and std == pytest.approx(0.0, abs=1e-9)  # the paper start is deterministic
