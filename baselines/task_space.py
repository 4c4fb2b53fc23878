"""Torque composition shared by the controllers: τ = g + J_Nᵀ ([Γ-coupling] + [f_x; f_n]).

Paper F (17) and its ref. [5]:

    τ = g + J_Nᵀ ( [[0, Γxn], [−Γxnᵀ, 0]] [ẋ; v] + [f_x; f_n] )
      = g + Jᵀ (f_x + Γxn v) + Nᵀ (f_n − Γxnᵀ ẋ),

where the Γxn terms are the power-conserving coupling F(25) (τ_dᵀ q̇ = 0) that cancels the
coupling blocks of the Coriolis matrix in the transformed dynamics.
"""

from __future__ import annotations

import numpy as np

from lc_envs.nullspace import NullspaceDecomposition

__all__ = ["task_space_torque", "coupling_torque"]


def coupling_torque(dec: NullspaceDecomposition) -> np.ndarray:
    """τ_d of F(25): J_Nᵀ [[0, Γxn], [−Γxnᵀ, 0]] [ẋ; v] [N m]; its power τ_dᵀ q̇ is zero."""
    return dec.J.T @ (dec.Gamma_xn * dec.v) - dec.N * float(dec.Gamma_xn @ dec.xdot)


def task_space_torque(dec: NullspaceDecomposition, g: np.ndarray, f_x: np.ndarray, f_n: float) -> np.ndarray:
    """g + J_Nᵀ ([Γ-coupling] [ẋ; v] + [f_x; f_n]) [N m]."""
    return g + dec.J.T @ (f_x + dec.Gamma_xn * dec.v) + dec.N * (f_n - float(dec.Gamma_xn @ dec.xdot))
