"""``cascaded``: Paper E Sec. V's comparison design, the rigid limit-cycle controller tracked
through the springs.

Outer loop: the rigid design (``rigid-lc``, Paper F ref. [5]) for the link side, with the
virtual potential U(η_d, q) − U(η_d, q̄_x(η_d)) (gravity and springs at the set point η_d),
gives the desired spring torque τ_des(q, q̇). Inner loop: the motors make the spring torque
τ_s = K(θ − q) track it (:mod:`baselines.torque_loop`), with one of three ``feedforward``
variants of the continuous law

    none:   τ_m = τ_s + a⁻¹ (−K_τ e − D_τ τ̇_s)                       (PD on the torque error only)
    first:  τ_m = τ_s + a⁻¹ (−K_τ e − D_τ ė)                          (τ̇_des in the derivative)
    full:   τ_m = τ_s + a⁻¹ (τ̈_des + K q̈ − K_τ e − D_τ ė)            (exact: ë + D_τ ė + K_τ e = 0)

with e = τ_s − τ_des and a = K B⁻¹. Only ``full`` has error dynamics independent of the
motion; ``none`` and ``first`` are driven by τ̈_des + K q̈ (and D_τ τ̇_des), which a high K_τ
makes small.

Discretization (option ``discretization``): ``exact`` (the default) reproduces each
variant's continuous closed loop at the samples; K_τ = 1e8 1/s² (10⁴ rad/s) could not be
sampled otherwise at the 1 ms control period (a zero-order hold needs Δt ≲ 1e-5 s: 4·10⁶
steps per 40 s episode). ``zoh`` holds the continuous law (the plain sampled PD torque
loop), for comparison with ``elastic-lc``'s realization of the same name. Both use the
model's τ̇_des, τ̈_des and q̈, q⃛; the variants differ in what the continuous controller
compensates. Like the paper's simulation, this design assumes no torque limit: at
K_τ = 1e8 the first milliseconds need motor torques of order 1e5 N m.

τ̇_des and τ̈_des come from the model along the Taylor curve (:mod:`baselines.derivatives`).

Option ``identify_drive`` (beyond the paper; on by default with ``adaptation``): the torque
loop, the spring torque it tracks, the one the adaptation balances and the outer loop's
potential U(η_d, q) use the K and B the motors' momentum balance determines
(:mod:`baselines.drive_identification`). η_d follows K, K(η_d − q*) = the gravity torque the
description's set point holds the links at q* with, as in ``elastic-lc``. With the description's
springs in U the rigid design regulates an energy whose spring term is not the plant's: under
springs 10 % softer the identified drive then left 0.069 J (docs/designs.md). With
``adaptation`` the set point holds the links at q* with the estimate's gravity, from each change
of the model on (:mod:`baselines.spring_drive`).
"""

from __future__ import annotations

import math

import numpy as np

from baselines.derivatives import link_acceleration_and_jerk, taylor_derivatives
from baselines.gains import CascadedGains, RigidGains
from baselines.rigid import RigidLimitCycleController
from baselines.spring_drive import SpringDriveController
from lc_envs.constrained_minimum import ConstrainedMinimizer
from lc_envs.potentials import ElasticPotential
from lc_envs.tasks import LimitCycleTask

__all__ = ["FEEDFORWARD_VARIANTS", "CascadedController"]

FEEDFORWARD_VARIANTS = ("none", "first", "full")


class CascadedController(SpringDriveController):
    """Paper E Sec. V: the rigid limit-cycle design tracked through the springs by a torque loop."""

    name = "cascaded"
    gains_class = CascadedGains
    state_attributes = ("_tau_des_ddot_prev",)
    plant_parts = ("q", "qdot", "theta", "theta_dot")

    def __init__(self, env, gains: CascadedGains | None = None, **overrides):
        super().__init__(env, gains, **overrides)
        plant = self._described(env)
        g = self.gains
        self.rigid = RigidLimitCycleController(
            env, RigidGains(K_H=g.K_H, K_x=g.K_x, D_x=g.D_x, model=g.model, model_mass_scale=g.model_mass_scale))
        # one model for both laws (an adapting controller rescales it in place)
        self.rigid.model, self.rigid.task = self.model, self.task
        self._start_drive(plant)
        #: the gravity torque K(η_d − q*) the springs hold the links at q* with: the description's,
        #: and the estimate's from the first change of the model on (None: a given set point)
        self._held_torque = None if self._q_star is None else self.K * (plant.eta_d - self._q_star)
        self._tau_des_ddot_prev = np.full(len(self.K), np.nan)  # no previous tick yet

    def _model_changed(self) -> None:
        if self._q_star is not None:  # the set point holds the links at q* with the estimate's gravity
            self._held_torque = self._holding_torque()
        self._build_task()

    def _drive_changed(self) -> None:
        self._build_task()

    def _build_task(self) -> None:
        """The outer loop's task on the controller's model and springs K: U(η_d, q) at the given
        set point, or at η_d = q* + K⁻¹ (the held gravity torque), which holds the links at q*."""
        described = self._described_task
        if self._q_star is None:
            eta_d, start = described.potential.eta, described.q_bar
        else:
            eta_d, start = self._q_star + self._held_torque / self.K, self._q_star
        potential = ElasticPotential(self.model, self.K, eta_d)
        q_bar = ConstrainedMinimizer(self.model, described.constraint).solve(potential, start)  # q*, to rounding
        self.task = LimitCycleTask(self.model, described.constraint, potential, q_bar, described.schedule)
        self.rigid.task = self.task

    def _reset(self, q: np.ndarray, qdot: np.ndarray, theta: np.ndarray, theta_dot: np.ndarray) -> None:
        self._tau_des_ddot_prev = np.full(len(self.K), np.nan)

    def _act(self, q: np.ndarray, qdot: np.ndarray, theta: np.ndarray, theta_dot: np.ndarray, h_d: float,
             link_torque: np.ndarray | None) -> np.ndarray:
        g = self.gains
        qddot, qdddot = link_acceleration_and_jerk(self.model, self.K, q, qdot, theta, theta_dot)
        tau_des = self.rigid.desired_torque(q, qdot, h_d)
        h = self.rigid.diagnostics()["H"]
        _, tau_des_dot, tau_des_ddot = taylor_derivatives(
            lambda q_, qdot_: self.rigid.desired_torque(q_, qdot_, h_d), (q, qdot), (qdot, qddot), (qddot, qdddot),
            g.fd_step, f0=tau_des)
        if link_torque is not None:  # held over the period: no derivatives
            tau_des = tau_des + link_torque
        # forcing of the continuous variant's error dynamics ë + D_τ ė + K_τ e = d
        if g.feedforward == "full":
            d = 0.0
        elif g.feedforward == "first":
            d = -(tau_des_ddot + self.K * qddot)
        else:
            d = -(tau_des_ddot + self.K * qddot) - g.D_tau * tau_des_dot
        tau_s = self.K * (theta - q)
        # τ⃛_des by the backward difference of τ̈_des: a third-order term of the prediction
        tau_des_dddot = 0.0 if math.isnan(self._tau_des_ddot_prev[0]) else (tau_des_ddot - self._tau_des_ddot_prev) / self.dt
        self._tau_des_ddot_prev = tau_des_ddot
        tau_m = self.loop.command(tau_s, self.K * (theta_dot - qdot), tau_des, tau_des_dot, tau_des_ddot,
                                  tau_des_dddot, qddot, qdddot, d)
        self._last = {"H": h, "tau_des": tau_des, "tau_error": tau_s - tau_des}
        return tau_m
