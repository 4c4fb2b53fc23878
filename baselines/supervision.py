"""A residual that starts from the rule of its mode and acts only where the base's model falls short
(the base off its model's submanifold, or its adaptation's class not explaining the measured
energy balance): :class:`Supervision`, the ``rule``, ``gate`` and ``gate_signal`` keywords of
:class:`~baselines.residual.ResidualEnv`.

A residual trained on one plant (a tool mounted, which no controller's model has) learns what
the base lacks there, and its torques are pure error on every other plant: on the nominal plant,
where the base and the rule of its mode hold the cycle at the exact model's precision, a policy
of the robot with its tool ended 2500–4700× above its base (docs/designs.md). These keywords bound
that cost:

- ``rule``: a hand-written rule of the mode (:mod:`baselines.rules`) acts where the agent does
  not, a = (1 − g) a_rule + g a_agent, g the gate below (g ≡ 1 without one: the agent alone). At
  g = 0 the design is the rule: the best non-learned design of the mode is what the learned
  one falls back to, not a base it has to rediscover; at g = 1 the agent acts alone, with the
  rule's action in its observation.
- ``gate`` = (x_low, x_high): g ∈ [0, 1] of the base's measured constraint error, ‖x̄‖, where x
  is the constraint coordinate the base's model computes from the measured state (the
  observation's ``x``) and x̄ its low-pass with time constant :data:`GATE_TIME`, zero at reset:
  g = 0 for ‖x̄‖ ≤ x_low, 1 for ‖x̄‖ ≥ x_high, linear between, and g = 0 for the first
  :data:`GATE_ARMING_TIME` after a reset. A base on its own model's
  submanifold holds x → 0 (ElasticArm's nominal plant: 6e-7 after 5 s; ‖x̄‖ below 1.1e-3 from
  2 s on with the observation noise of ``obs-noise``, the gate shut from 0.9 s on without it),
  while a plant its model lacks leaves a steady offset its constraint
  loop cannot remove (1.5 kg at the last link's tip: 0.037; the last link's centre of mass 3 cm
  off or springs 10 % softer: 0.021), which the filter passes. The start's transient is no
  such offset, and the gate is not armed during it: x from a random start near the submanifold
  is up to 0.1 and its low-pass up to 0.02, as large as the springs' offset, and a policy trained
  on the tool, let act there, held the nominal arm off its submanifold for the whole episode
  (0.11–0.35 J where the rule is at 1e-5). Armed after it, the gate stays shut on the nominal
  plant on every start we ran (‖x̄‖ at most 1.6e-3 at 1.5 s). What it does not cover: a disturbance
  of the nominal arm that keeps x̄ above x_low for a while (a push) lets the agent act there too.
  The thresholds are in the units of the plant's constraint coordinates.
- ``gate_signal="misfit"``: the gate reads instead the misfit of the base's model adaptation
  (:attr:`baselines.adaptation.EnergyBalanceEstimator.misfit`: how much worse the model the
  adaptation offers predicts the measured energy balance than its class's own fit explains it,
  such as a candidate held at its bounds; a base ``+adaptation`` only), with (low, high) in those units and armed
  :data:`MISFIT_ARMING_TIME` after a reset. Where the constraint error does not separate the
  plants, this can: FrictionArm's sliding-mode law chatters about its submanifold with or
  without a tool (the mean of x over 5–10 s 5e-5 on the nominal plant, 7e-4 with the 0.5 kg
  tool, and noise makes ‖x̄‖ up to 2.4e-3 on the nominal plant), while the misfit from 3 s on
  stays below 17 under the model errors of its class, delay, noise, twice the friction and low
  energy, and with the forearm's centre of mass 3 cm off but for one second at 425 on a start
  friction has stopped (a gate would open for that second), and with the tool is 37–4.7e5
  from 5 s on, on every start (10–24 at 4 s on three; :mod:`baselines.adaptation`). What it
  does not cover: the tool behind delay and noise, where the noise swamps the misfit.

Nothing here reads the plant: x is the base model's, the rule acts on the observation (the
observation contract of :mod:`baselines.residual`). The observation gains the gate (``gate``,
one entry) and the rule's action (``rule_action``): what the agent's next action is weighed
by and against. The rule and the filter are state of the environment: :meth:`state_dict` and
``reset(options={"supervision_state": ...})`` save and restore them (the return maps of
:mod:`eval.floquet`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from baselines.rules import RULES, ResidualRule
from lc_envs.validation import as_scalar

if TYPE_CHECKING:
    from baselines.residual import ResidualEnv

__all__ = ["GATE_ARMING_TIME", "GATE_SIGNALS", "GATE_TIME", "MISFIT_ARMING_TIME", "Supervision", "check_gate",
           "check_gate_signal"]

#: the time constant [s] of the low-pass of the base's constraint error the gate reads: longer than
#: a start's transient off the submanifold (about 0.3 s on ElasticArm), so that noise and the
#: transient's peak are averaged, short against the 8 s before the metrics' final window
GATE_TIME = 0.5
#: the time [s] after a reset before the gate may open: the start's transient has passed (x below
#: 2.5e-3 by 1 s on ElasticArm) and its low-pass has decayed below the thresholds
GATE_ARMING_TIME = 1.5
#: the same for ``gate_signal="misfit"``: the adaptation's estimate settles from a random start
#: within about 2 s (FrictionArm: the misfit over the second second up to 3.5e3 under a model
#: error of its class, below 17 from 3 s on), and the misfit averages the second before
MISFIT_ARMING_TIME = 3.0
#: the signals a gate can read
GATE_SIGNALS = ("constraint", "misfit")


def check_gate_signal(gate_signal: Any, gate: Any) -> str:
    """``gate_signal`` if it is one of :data:`GATE_SIGNALS` and, other than the default, comes with
    a gate; else ValueError naming the fault."""
    if gate_signal not in GATE_SIGNALS:
        raise ValueError(f"gate_signal must be one of {GATE_SIGNALS}, got {gate_signal!r}")
    if gate_signal != "constraint" and gate is None:
        raise ValueError(f"gate_signal={gate_signal!r} is the signal of a gate: pass gate=[low, high] too")
    return gate_signal


def check_gate(gate: Any) -> tuple[float, float] | None:
    """``gate`` as (low, high) with 0 ≤ low < high, or ValueError naming the range."""
    if gate is None:
        return None
    if not isinstance(gate, (list, tuple)) or len(gate) != 2:
        raise ValueError(f"gate must be [low, high] (the gate signal's value where the residual starts and is fully "
                         f"on), got {gate!r}")
    low = as_scalar(gate[0], "gate low", low=0.0)
    high = as_scalar(gate[1], "gate high", low=low, low_inclusive=False)
    return low, high


class Supervision:
    """The rule beside the agent and the gate on its action (module docstring).

    Args:
        env: the residual environment, with its observation slices set (the rule reads them).
        rule: a rule name of :data:`~baselines.rules.RULES` for the environment's mode, or None.
        gate: (low, high) of the gate's signal, or None (g ≡ 1).
        gate_signal: what the gate reads, one of :data:`GATE_SIGNALS` (module docstring).
    """

    def __init__(self, env: ResidualEnv, rule: str | None, gate: Any, gate_signal: str = "constraint"):
        self.gate_bounds = check_gate(gate)
        gate_signal = check_gate_signal(gate_signal, gate)
        if gate_signal == "misfit" and getattr(env.base, "adaptation", None) is None:
            raise ValueError("gate_signal='misfit' reads the base's model adaptation: give a base '<controller>+adaptation'")
        self.gate_signal = gate_signal
        self._env = env
        self._arming = MISFIT_ARMING_TIME if gate_signal == "misfit" else GATE_ARMING_TIME
        if rule is not None and (not isinstance(rule, str) or rule not in RULES):
            raise ValueError(f"rule must be one of {tuple(RULES)} or None, got {rule!r}")
        self.rule: ResidualRule | None = None if rule is None else RULES[rule](env)
        self._size = env.action_space.shape[0]
        self._x_slice = env.obs_slices["x"]
        self._alpha = -math.expm1(-env.dt / GATE_TIME)  # the filter's gain per agent step
        # the agent's period in control ticks, which the rule's gains are for: where the caller
        # steps the environment tick by tick (eval.floquet holds the action), the rule and the
        # gate still move once per agent period
        self._period_ticks = env.action_repeat
        self._ticks = 0
        self._dt = env.dt
        self.age = 0.0  # [s] since the reset, in agent periods
        self.x_bar = np.zeros(self._x_slice.stop - self._x_slice.start)
        self.gate = 1.0
        self.rule_action = np.zeros(self._size)

    def feature_sizes(self) -> list[tuple[str, int]]:
        """Names and sizes of the entries appended to the observation."""
        sizes = [("gate", 1)] if self.gate_bounds is not None else []
        return sizes + ([("rule_action", self._size)] if self.rule is not None else [])

    def reset(self, features: np.ndarray) -> np.ndarray:
        """Start an episode at the observation ``features`` (the residual environment's, without these
        entries); returns the entries."""
        self.x_bar[:] = 0.0
        self.age = -self._dt  # the update at the reset's observation brings it to 0
        if self.rule is not None:
            self.rule.reset(features)
        self._ticks = self._period_ticks
        return self.observe(features, 0)

    def observe(self, features: np.ndarray, ticks: int) -> np.ndarray:
        """Take in the observation ``ticks`` control ticks after the last: once an agent period has
        passed, update the filter and the gate and ask the rule for its next action; returns the
        entries appended to the observation."""
        self._ticks += ticks
        if self._ticks < self._period_ticks:
            return self.entries()
        self._ticks = 0
        self.age += self._dt
        if self.gate_bounds is not None:
            low, high = self.gate_bounds
            if self.gate_signal == "misfit":  # the base read at every period: plant_randomization rebuilds it
                signal = self._env.base.adaptation.misfit
            else:
                self.x_bar += self._alpha * (features[self._x_slice] - self.x_bar)
                signal = float(np.linalg.norm(self.x_bar))
            opened = min(max((signal - low) / (high - low), 0.0), 1.0)
            self.gate = opened if self.age >= self._arming - 1e-9 else 0.0
        if self.rule is not None:
            self.rule_action = np.asarray(self.rule.act(features), dtype=np.float64)
        return self.entries()

    def entries(self) -> np.ndarray:
        """The entries appended to the observation, in :meth:`feature_sizes` order."""
        parts = [[self.gate]] if self.gate_bounds is not None else []
        return np.concatenate(parts + ([self.rule_action] if self.rule is not None else []))

    def action(self, agent_action: np.ndarray) -> np.ndarray:
        """The action the mode applies: (1 − g) a_rule + g a_agent (a_agent without a rule)."""
        if self.rule is None:
            return self.gate * agent_action
        return (1.0 - self.gate) * self.rule_action + self.gate * agent_action

    def state_dict(self) -> dict[str, np.ndarray]:
        """A copy of the filter, the gate, the rule's next action, the ticks since they moved, the
        time since the reset and the rule's state."""
        state = {"x_bar": self.x_bar.copy(), "gate": np.array(self.gate), "rule_action": self.rule_action.copy(),
                 "ticks": np.array(self._ticks), "age": np.array(self.age)}
        if self.rule is not None:
            state.update({f"rule.{k}": np.array(v, copy=True) for k, v in self.rule.state_dict().items()})
        return state

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore a :meth:`state_dict`."""
        self.x_bar[:] = state["x_bar"]
        self.gate = float(state["gate"])
        self.rule_action = np.array(state["rule_action"], dtype=np.float64)
        self._ticks = int(state["ticks"])
        self.age = float(state["age"])
        if self.rule is not None:
            self.rule.load_state_dict({k[5:]: v for k, v in state.items() if k.startswith("rule.")})
