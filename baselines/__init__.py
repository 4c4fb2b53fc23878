"""Analytic limit-cycle controllers of Papers E and F as policies, trained SB3 policies, and
the residual-action wrappers that put a learned policy on top of a controller.

>>> import gymnasium as gym, lc_envs
>>> from baselines import make_controller
>>> env = gym.make("lc_envs/FrictionArm-v0")
>>> ctrl = make_controller("friction-lc", env)
>>> obs, _ = env.reset(seed=0); ctrl.reset(obs)
>>> obs, *_ = env.step(ctrl.act(obs))
"""

from baselines.gains import Gains, default_gains
from baselines.policy import AnalyticController
from baselines.registry import CONTROLLERS, controller_names, make_controller

__all__ = ["CONTROLLERS", "AnalyticController", "Gains", "controller_names", "default_gains", "make_controller"]
