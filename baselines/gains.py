"""Default gains of the analytic controllers, per environment, and how they map to the papers.

FrictionArm-v0, Paper F Table I ("gains used for one arm"): the table lists six entries per
arm for D_s and K_s, one per joint; our constraint F(27) has five coordinates, x_i for
joints i = 2..6 (joint 1 is the free one), so coordinate x_i takes the entry of joint i and
the first entry is dropped:

    D_s = diag(60, 50, 66, 51, 51) 1/s,   K_s = diag(2.5, 2, 1.5, 1, 1) N m s/rad,
    κ = 30 1/s,  Q_s = 0.07 1/s,  P = diag(10·I₆, 1·I₆) (viscous, Coulomb),  K_H = 5 s/rad².

The rigid controller of Paper F's ref. [5] (``rigid-lc``) has a PD on x instead of the sliding
PID; its defaults are the sliding PID's proportional action without the integral:
f_x = −K_s (ẋ + D_s x), i.e. K_x = K_s D_s, D_x = K_s.

ElasticArm-v0, Paper E Table II: K_x = diag(400 N/m, 400 N m/rad), D_x = diag(36 N s/m,
36 N m s/rad), K_τ = 1600 1/s², D_τ = 64 1/s, K_η = 100 N m/rad, D_η = 16 N m s/rad,
K_H = 0.3 1/J (the table prints s²/(kg m²)).

The cascaded design of Paper E Sec. V uses the rigid law with Table II's K_x, D_x and the
torque-loop gains of Fig. 9 (K_τ = 1e4 1/s², D_τ = 160 1/s; the high-gain case 1e8, 16³).
The paper gives no K_H for it; K_H = 5 s/rad² makes the ideal (perfectly tracked) cascade
reach H_d about as fast as ``elastic-lc`` from the paper start (within 1 % after 2 s).
Feedforward ``none`` (a PD on the torque error, no derivatives of τ_des) is the variant that
the paper's argument about Fig. 9 implies (README, Paper E).
"""

from __future__ import annotations

import numpy as np

__all__ = ["DEFAULT_GAINS"]

_FRICTION_D_S = np.array([60.0, 50.0, 66.0, 51.0, 51.0])
_FRICTION_K_S = np.array([2.5, 2.0, 1.5, 1.0, 1.0])

DEFAULT_GAINS: dict[tuple[str, str], dict[str, object]] = {
    ("lc_envs/ElasticArm-v0", "elastic-lc"): {
        "K_x": [400.0, 400.0], "D_x": [36.0, 36.0], "K_tau": 1600.0, "D_tau": 64.0, "K_eta": 100.0, "D_eta": 16.0,
        "K_H": 0.3, "alpha": 0.0,
    },
    ("lc_envs/ElasticArm-v0", "cascaded"): {
        "K_x": [400.0, 400.0], "D_x": [36.0, 36.0], "K_H": 5.0, "K_tau": 1e4, "D_tau": 160.0, "feedforward": "none",
    },
    ("lc_envs/FrictionArm-v0", "friction-lc"): {
        "K_H": 5.0, "kappa": 30.0, "Q_s": 0.07, "D_s": _FRICTION_D_S, "K_s": _FRICTION_K_S,
        "P": np.r_[np.full(6, 10.0), np.full(6, 1.0)],
    },
    ("lc_envs/FrictionArm-v0", "rigid-lc"): {
        "K_H": 5.0, "K_x": _FRICTION_K_S * _FRICTION_D_S, "D_x": _FRICTION_K_S,
    },
}
