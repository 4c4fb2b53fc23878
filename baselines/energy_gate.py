"""The energy-deficit gate of the forces that restart an arm friction has slowed or stopped.

A law whose energy loop works through the motion (Paper F's pumping force −K_H H̃ v) exerts
nothing on an arm at rest. The forces that make up for it, friction-lc's breakaway force
(:mod:`baselines.friction`) and the residual modes ``push`` and ``push_target``
(:mod:`baselines.residual_modes`), act only while the controller's own model measures an
energy deficit: g = 0 while H ≥ 0.9 H_d, 1 at H ≤ 0.7 H_d, linear in between. On the cycle
g = 0, and the law is the one the theory is about.
"""

from __future__ import annotations

__all__ = ["PUSH_GATE", "deficit_gate"]

#: the energy deficits 1 − H/H_d where the gate starts to open and where it is fully open
PUSH_GATE = (0.1, 0.3)


def deficit_gate(energy: float, h_d: float) -> float:
    """g in [0, 1] at the energy ``energy`` [J] a controller's model measures; 0 for H_d ≤ 0
    (no cycle to restart)."""
    if h_d <= 0.0:
        return 0.0
    start, full = PUSH_GATE
    deficit = 1.0 - energy / h_d
    return min(max((deficit - start) / (full - start), 0.0), 1.0)
