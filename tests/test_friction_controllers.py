"""Paper F's controllers checked against their theory along simulated trajectories."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

from baselines import make_controller
from baselines.friction import FrictionCompensatedController

F = "lc_envs/FrictionArm-v0"


def _on_submanifold(env, s=0.1):
    base = env.unwrapped
    z = base.task.nullspace.evaluate(base.task.q_bar, np.zeros(6)).Z
    return {"q": base.task.q_bar + s * z, "qdot": np.zeros(6)}


def _run(env, ctrl, options=None, seconds=None):
    """Simulate; return per-tick (V_n, |s̃|max, ‖x‖, ‖ẋ‖, H, σ, π̂) with the state before the update."""
    base = env.unwrapped
    obs, _ = env.reset(seed=0, options=options)
    ctrl.reset(obs)
    pi = base.friction_parameters
    rows = []
    steps = int(round((seconds or base.config.episode_seconds) / base.control_dt))
    for _ in range(steps):
        u = ctrl.act(obs)
        d = ctrl.diagnostics()
        if "pi_hat" in d:  # friction-lc
            h_tilde = d["H"] - obs[-1]
            e = pi - d["pi_hat"]
            v_n, s_tilde = 0.5 * (h_tilde**2 + e @ (e / ctrl.gains.P)), np.abs(d["s_tilde"]).max()
        else:
            v_n = s_tilde = None
        obs, _, _, truncated, info = env.step(u)
        rows.append((v_n, s_tilde, np.linalg.norm(info["x"]), np.linalg.norm(info["xdot"]),
                     info["H"], d.get("sigma"), d.get("pi_hat")))
        if truncated:
            break
    return rows


@pytest.mark.parametrize("dt", [1e-3, 5e-4])
def test_lyapunov_function_vn_is_non_increasing(dt):
    """V_n = ½(H̃² + eᵀP⁻¹e), e = π − π̂, on the submanifold: V̇_n = −K_H v² H̃² ≤ 0.

    Viscous friction only (Y π is then exactly what MuJoCo applies). The arm leaves the
    submanifold slightly (the sliding PID does not cancel the friction projected on x), so
    V_n may rise by rounding-size amounts; those shrink with the control period.
    """
    env = gym.make(F, control_dt=dt, physics_dt=dt, coulomb_friction=0.0, episode_seconds=6.0)
    ctrl = make_controller("friction-lc", env)
    v = np.array([r[0] for r in _run(env, ctrl, _on_submanifold(env))])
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
    v = np.array([r[0] for r in _run(env, ctrl, _on_submanifold(env))])
    assert v[-1] > 1.5 * v[0]


def test_compensation_reaches_h_d_and_the_rigid_law_does_not():
    """Paper F Figs. 6-8 with the default plant friction."""
    env = gym.make(F, episode_seconds=20.0)
    rows = _run(env, make_controller("friction-lc", env))
    h = np.array([r[4] for r in rows])
    assert abs(h[-4000:].mean() - 0.2) < 0.005
    env = gym.make(F, episode_seconds=20.0)
    rows = _run(env, make_controller("rigid-lc", env))
    assert np.array([r[4] for r in rows])[-4000:].mean() < 0.05


def test_adaptation_learns_dissipation_and_settles():
    env = gym.make(F, episode_seconds=20.0)
    rows = _run(env, make_controller("friction-lc", env))
    pi_hat = np.array([r[6] for r in rows])
    # the moving joints' estimates became dissipative (π̂ < 0): the elbow carries most of the motion
    assert pi_hat[-1, 3] < -0.1 and pi_hat[-1, 9] < -0.01
    # π̂ settles: its change over the last 5 s is small against its value
    assert np.abs(pi_hat[-1] - pi_hat[-5000]).max() < 0.05 * np.abs(pi_hat[-1]).max()


def test_sliding_mode_is_reached_and_kept_when_q_s_dominates():
    """Paper F (21): s̃ᵀṡ̃ ≤ −μ|s̃| needs Q_s > |ṡ_r|. With a Q_s that satisfies it, s̃ stays
    within the chattering band of the sampled sgn (O(Q_s Δt)), σ settles, x, ẋ → 0.

    (Table I's Q_s = 0.07 1/s is below |ṡ_r| on this plant with friction, so there s̃ is not
    held at zero; README, friction-paper.)
    """
    for dt in (1e-3, 5e-4):
        q_s = 5.0
        env = gym.make(F, control_dt=dt, physics_dt=dt, coulomb_friction=0.0, episode_seconds=6.0)
        rows = _run(env, make_controller("friction-lc", env, Q_s=q_s))
        late = rows[int(2.0 / dt):]
        s_tilde = np.array([r[1] for r in late])
        assert s_tilde.max() < 3.0 * q_s * dt
        x = np.array([r[2] for r in rows])
        assert x[-1] < 1e-3 * x[0]
        # ẋ = s − D_s x with s = s_d + s̃ → 0: ẋ stays within the chattering band of s̃
        assert np.array([r[3] for r in late]).max() < 3.0 * q_s * dt * np.sqrt(5)
        sigma = np.array([r[5] for r in rows])
        assert np.abs(sigma[-1] - sigma[-1000]).max() < 0.05 * np.abs(sigma[-1]).max() + 5 * dt


def test_frictionless_sliding_variable_stays_at_zero_up_to_sampling():
    """Without friction J^{+M}ᵀYπ = 0: from s̃(t0) = 0, σ(t0) = 0 the continuous closed loop keeps
    s_r = s̃ = 0. Sampled, s̃ leaves zero by O(Δt) in the initial transient: halving Δt halves it."""
    peaks = []
    for dt in (1e-3, 5e-4):
        env = gym.make(F, control_dt=dt, physics_dt=dt, coulomb_friction=0.0, viscous_friction=0.0,
                       episode_seconds=3.0)
        rows = _run(env, make_controller("friction-lc", env))
        s_tilde = np.array([r[1] for r in rows])
        peaks.append(s_tilde.max())
        assert s_tilde.max() < 50.0 * dt and s_tilde[-1] < 0.05 * dt
        assert rows[-1][2] < 1e-5  # x → 0
    assert peaks[0] / peaks[1] > 1.7


@pytest.mark.parametrize("dt", [1e-3, 5e-4])
def test_rigid_law_regulates_energy_on_a_frictionless_plant(dt):
    """H → H_d; the sampled-data (zero-order hold) offset is first order in Δt."""
    env = gym.make(F, control_dt=dt, physics_dt=dt, coulomb_friction=0.0, viscous_friction=0.0, episode_seconds=15.0)
    rows = _run(env, make_controller("rigid-lc", env))
    h = np.array([r[4] for r in rows])
    offset = abs(h[-int(3 / dt):].mean() - 0.2)
    assert offset < 5.0 * dt  # measured: 0.0038 J at 1 ms, 0.0019 J at 0.5 ms
    assert rows[-1][2] < 1e-4


def test_projection_keeps_estimates_dissipative_after_a_big_push():
    push = [{"time": 5.0, "site": "palm", "impulse": [0.0, 0.0, 2.0]}]
    results = {}
    for projection in (False, True):
        env = gym.make(F, episode_seconds=20.0, pushes=push)
        ctrl = make_controller("friction-lc", env, projection=projection)
        rows = _run(env, ctrl)
        results[projection] = (np.array([r[4] for r in rows])[-3000:].mean(), rows[-1][6])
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
