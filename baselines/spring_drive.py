"""What the elastic-joint controllers share: the drive's springs K and motors B, the spring
torque K(θ − q) the links receive, and the sampled torque loop built from them
(:mod:`baselines.torque_loop`), with K and B those of the description until the drive's
identification (``identify_drive``, :mod:`baselines.drive_identification`) replaces them;
and the link angles q* at which the set point η_d holds the links.

The environment's set point is η_d = q* + K⁻¹ g(q*) of its own plant (unless one is given):
the springs hold the links at q*, the centre of the desired orbit. The description's η_d is
that of the description's gravity. A controller whose model adapts (``+adaptation``) holds
the links at q* with its estimate's gravity, K(η_d − q*) = g_θ̂(q*), from each model change on:
under a payload the description's η_d holds them elsewhere, and the regulated orbit is then
centred at q̄_x(η_d) ≠ q*. Measured on the elastic Panda with half the last link's mass as a
payload: with the description's η_d the estimated model is within 2 % of the plant's last
link, yet the arm's centre sits 0.007 rad off q* and the plant's energy swings by ±0.16 J
along the orbit (0.11 J RMS); with the estimate's η_d the energy error is 1.4e-4 to 7.7e-4 J
on four of five starts (docs/designs.md)."""

from __future__ import annotations

import numpy as np

from baselines.policy import AnalyticController
from baselines.torque_loop import SpringTorqueLoop

__all__ = ["SpringDriveController"]


class SpringDriveController(AnalyticController):
    """Base of ``elastic-lc`` and ``cascaded``: K, B and the torque loop ``loop``."""

    def _start_drive(self, plant) -> None:
        """K and B of the plant the model comes from, the torque loop, their identification,
        and q* (None where a set point is given, in the gains or the environment's options)."""
        self.K = plant.stiffness.copy()
        self.B = plant.motor_inertia.copy()
        set_point = getattr(self.gains, "eta_d", None) is not None or getattr(plant.config, "eta_d", None) is not None
        #: the link angles the set point holds the links at [rad] (None: a given set point, which stays)
        self._q_star = None if set_point else plant.task.q_bar.copy()
        self._build_loop()
        self._identify_drive(self.K, self.B)

    def _build_loop(self) -> None:
        g = self.gains
        self.loop = SpringTorqueLoop(self.K, self.B, g.K_tau, g.D_tau, self.dt, g.discretization)

    def _holding_torque(self) -> np.ndarray:
        """g(q*) [N m] on the controller's current model: the spring torque K(η_d − q*) that
        holds its links at q* (module docstring)."""
        return self.model.gravity(self._q_star)

    def _drive_torque(self, parts: tuple[np.ndarray, ...], command: np.ndarray) -> np.ndarray:
        return self.K * (parts[2] - parts[0])

    def _set_drive(self, motor_inertia: np.ndarray, stiffness: np.ndarray) -> None:
        if np.array_equal(stiffness, self.K) and np.array_equal(motor_inertia, self.B):
            return
        self.K, self.B = stiffness.copy(), motor_inertia.copy()
        self._build_loop()
        self._drive_changed()

    def _drive_changed(self) -> None:
        """Refresh what else depends on K and B (subclasses)."""
