"""Declarative expectations of a scenario: a metric of a case compared with a bound.

An :class:`Expectation` reads means over seeds from a run's summary and writes its own
description and measured text, e.g.

    Expectation(Value("cascaded-1e4", "energy_rmse", phase=1), ">=", Value("cascaded-1e8", "energy_rmse", phase=1),
                factor=2.0, source="Fig. 9")

reads "cascaded-1e4: phase 1 energy_rmse >= 2 × cascaded-1e8: phase 1 energy_rmse (Fig. 9)".
"""

from __future__ import annotations

import operator
from dataclasses import dataclass
from typing import Any

from eval.metrics import METRIC_UNITS

__all__ = ["Expectation", "Value"]

_OPS = {"<=": operator.le, "<": operator.lt, ">=": operator.ge, ">": operator.gt}


@dataclass(frozen=True)
class Value:
    """The mean over seeds of one metric of one case, over the episode or one phase.

    Attributes:
        case: case name.
        metric: metric name (:data:`eval.metrics.METRIC_NAMES`).
        phase: 1-based constant-H_d segment, or None for the whole episode.
    """

    case: str
    metric: str
    phase: int | None = None

    def read(self, summary: dict[str, dict[str, Any]]) -> float:
        """The value in a summary (KeyError, IndexError or TypeError where it is missing)."""
        entry = summary[self.case]["metrics"] if self.phase is None else summary[self.case]["phases"][self.phase - 1]
        mean = entry[self.metric]["mean"]
        if mean is None:
            raise TypeError(f"{self} is null")
        return float(mean)

    @property
    def unit(self) -> str:
        unit = METRIC_UNITS.get(self.metric, "")
        return "" if unit in ("", "–", "x") else f" {unit}"

    def __str__(self) -> str:
        return f"{self.case}: {self.metric}" if self.phase is None else f"{self.case}: phase {self.phase} {self.metric}"


@dataclass(frozen=True)
class Expectation:
    """``value op factor · bound`` (or ``|value − around| op factor · bound``).

    Attributes:
        value: what is checked.
        op: one of ``<=``, ``<``, ``>=``, ``>``.
        bound: a number (in the metric's unit) or another :class:`Value`.
        factor: multiplies the bound.
        around: compare the distance of the value from this number instead of the value.
        source: where the expectation comes from (a figure of the paper, a theorem).
    """

    value: Value
    op: str
    bound: float | Value
    factor: float = 1.0
    around: float | None = None
    source: str = ""

    def __post_init__(self):
        if self.op not in _OPS:
            raise ValueError(f"op must be one of {', '.join(_OPS)}, got {self.op!r}")

    @property
    def description(self) -> str:
        left = str(self.value) if self.around is None else f"|{self.value} − {self.around:g}|"
        scale = "" if self.factor == 1.0 else f"{self.factor:g} × "
        right = f"{scale}{self.bound}" if isinstance(self.bound, Value) else f"{self.factor * self.bound:g}{self.value.unit}"
        return f"{left} {self.op} {right}" + (f" ({self.source})" if self.source else "")

    def evaluate(self, summary: dict[str, dict[str, Any]]) -> tuple[bool, str]:
        """(passed, measured text); raises where a value is missing from the summary."""
        x = self.value.read(summary)
        lhs = x if self.around is None else abs(x - self.around)
        if isinstance(self.bound, Value):
            b = self.bound.read(summary)
            measured = f"{x:.4g}{self.value.unit} vs {b:.4g}{self.bound.unit}"
        else:
            b = self.bound
            measured = f"{x:.4g}{self.value.unit}"
        return bool(_OPS[self.op](lhs, self.factor * b)), measured
