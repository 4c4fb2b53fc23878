"""What the elastic-joint controllers share: the drive's springs K and motors B, the spring
torque K(θ − q) the links receive, and the sampled torque loop built from them
(:mod:`baselines.torque_loop`), with K and B those of the description until the drive's
identification (``identify_drive``, :mod:`baselines.drive_identification`) replaces them."""

from __future__ import annotations

import numpy as np

from baselines.policy import AnalyticController
from baselines.torque_loop import SpringTorqueLoop

__all__ = ["SpringDriveController"]


class SpringDriveController(AnalyticController):
    """Base of ``elastic-lc`` and ``cascaded``: K, B and the torque loop ``loop``."""

    def _start_drive(self, plant) -> None:
        """K and B of the plant the model comes from, the torque loop, and their identification."""
        self.K = plant.stiffness.copy()
        self.B = plant.motor_inertia.copy()
        self._build_loop()
        self._identify_drive(self.K, self.B)

    def _build_loop(self) -> None:
        g = self.gains
        self.loop = SpringTorqueLoop(self.K, self.B, g.K_tau, g.D_tau, self.dt, g.discretization)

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
