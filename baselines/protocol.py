"""The policy protocol: what the rollouts, the runner and the Floquet estimate call.

Analytic controllers (:class:`~baselines.policy.AnalyticController`), trained policies
(:class:`~baselines.learned.SB3Policy`), the zero residual
(:class:`~baselines.residual.ZeroResidual`) and the hand-written residual rules
(:mod:`baselines.rules`) all satisfy :class:`Policy`; :func:`make_policy` builds any of them
by name.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np

__all__ = ["Policy", "check_unwrapped_spaces", "make_policy", "policy_names"]


@runtime_checkable
class Policy(Protocol):
    """A policy with an internal state, acting on one observation at a time."""

    #: the name records and tables use
    name: str

    def check_env(self, env: gym.Env) -> None:
        """Raise ValueError if ``env`` is not an environment the policy acts in."""

    def reset(self, obs: np.ndarray) -> None:
        """Start an episode at its first observation."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The action for one observation (one control tick or agent step)."""

    def state_dict(self) -> dict[str, np.ndarray]:
        """A copy of the internal state (to restore it later, e.g. for return maps)."""

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore an internal state from :meth:`state_dict`."""


def check_unwrapped_spaces(env: gym.Env, who: str) -> None:
    """ValueError unless ``env`` acts and observes as its innermost environment does.

    A policy of this package reads the plant's (or residual environment's) observations and
    gives actions in its units (torques in N m, residuals in [−1, 1]); a wrapper in between
    that transforms actions or observations (any ``gym.ActionWrapper`` or
    ``gym.ObservationWrapper``: ``RescaleAction``, ``ClipAction``, ``NormalizeObservation``...,
    or any wrapper that changes a space) would turn them into something else without a word.
    Wrappers that pass both through (``TimeLimit``, ``RecordEpisodeStatistics``, SB3's
    ``Monitor``) are accepted.
    """
    inner, layer, found = env.unwrapped, env, []
    while layer is not inner and hasattr(layer, "env"):
        changes = [kind for kind in ("action_space", "observation_space")
                   if getattr(layer, kind) != getattr(layer.env, kind)]
        if changes or isinstance(layer, (gym.ActionWrapper, gym.ObservationWrapper)):
            found.append(type(layer).__name__)
        layer = layer.env
    if found:
        raise ValueError(
            f"{who}: {', '.join(found)} between the environment and {type(inner).__name__} transforms its actions or "
            f"observations, and the policy reads and acts in {type(inner).__name__}'s own (torques in N m, "
            f"residuals in [-1, 1]). Build the policy on the environment without that wrapper, and apply the "
            f"transformation to the policy's input and output yourself if you need it")


def policy_names(env_id: str | None = None) -> list[str]:
    """The names :func:`make_policy` accepts (those for ``env_id`` if given): the registry's
    controllers, ``"zero-residual"`` and the residual rules."""
    from baselines.registry import controller_names
    from baselines.residual import ZeroResidual
    from baselines.rules import RULES

    return [*controller_names(env_id), ZeroResidual.name, *RULES]


def make_policy(name: str, env: gym.Env, **kwargs: Any) -> Policy:
    """The policy of a name for ``env``: ``"zero-residual"`` (the base of a residual
    environment alone) or a residual rule (:mod:`baselines.rules`), neither with options, or a
    registry controller with its options (:func:`baselines.make_controller`,
    ``"<controller>+adaptation"`` included)."""
    from baselines.registry import make_controller
    from baselines.residual import ZeroResidual
    from baselines.rules import RULES

    if name == ZeroResidual.name or name in RULES:
        if kwargs:
            raise ValueError(f"{name} takes no options, got {', '.join(kwargs)}")
        return ZeroResidual(env) if name == ZeroResidual.name else RULES[name](env)
    return make_controller(name, env, **kwargs)
