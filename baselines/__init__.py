"""Analytic limit-cycle controllers of Papers E and F as policies, and residual RL training."""
