"""The limit-cycle task's reward: the energy error, the constraint error and the effort.

    r = −w_H ℓ(H̃², σ_H) − w_x ℓ(‖x‖², σ_x) − w_u ‖u‖²,

with ℓ(e², σ) = e² (quadratic, σ = None) or the Cauchy loss σ² log(1 + e²/σ²): the same near
zero, logarithmic beyond σ, so that the large errors of a transient do not swamp the reward
of the precision near the cycle. The terms are reported separately in ``info``
(``reward_energy``, ``reward_constraint``, ``reward_effort``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["LimitCycleReward", "cauchy_loss"]


def cauchy_loss(square: float, scale: float | None) -> float:
    """The squared error itself, or its Cauchy loss σ² log(1 + e²/σ²) with σ = ``scale``."""
    if scale is None:
        return square
    return scale * scale * math.log1p(square / (scale * scale))


@dataclasses.dataclass(frozen=True)
class LimitCycleReward:
    """The weights and scales of the reward (module docstring).

    Attributes:
        energy_weight: w_H [1/J²].
        constraint_weight: w_x [1/(unit of x)²].
        effort_weight: w_u [1/(N m)²].
        energy_scale: σ_H [J], or None for the quadratic loss.
        constraint_scale: σ_x [units of x], or None.
    """

    energy_weight: float
    constraint_weight: float
    effort_weight: float
    energy_scale: float | None = None
    constraint_scale: float | None = None

    def add_terms(self, info: dict, h_tilde: float, x: np.ndarray, u_sq: float) -> None:
        """Write the three reward terms for H̃ [J], x and ‖u‖² [N² m²] of the applied torques into ``info``."""
        info["reward_energy"] = -self.energy_weight * cauchy_loss(h_tilde * h_tilde, self.energy_scale)
        info["reward_constraint"] = -self.constraint_weight * cauchy_loss(float(x.dot(x)), self.constraint_scale)
        info["reward_effort"] = -self.effort_weight * u_sq
