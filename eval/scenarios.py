"""Named sets of evaluation cases (``lc-eval --scenario NAME``), with the expectations they check.

The cases and scenarios are :mod:`eval.case`'s; the papers' scenarios are defined in
:mod:`eval.scenarios_papers`, the catalogue robots' in :mod:`eval.scenarios_robots`, the others in
:mod:`eval.scenarios_maps`. A new scenario is a
:class:`Scenario` in one of them, listed in :data:`SCENARIOS`.
"""

from __future__ import annotations

from eval.case import Case, Grid, Scenario, Sweep
from eval.scenarios_maps import (
    BASIN,
    DEFAULT,
    DESIGNS_ELASTIC,
    DESIGNS_ELASTIC_MODEL,
    DESIGNS_FRICTION,
    DESIGNS_ROBOTS,
    ENVELOPE_ELASTIC_MAP,
    ENVELOPE_FRICTION_MAP,
    SWEEPS,
)
from eval.scenarios_papers import (
    CASCADE_VARIANTS,
    DISCRETIZATION,
    ELASTIC_PAPER,
    FRICTION_BIGPUSH,
    FRICTION_PAPER,
    FRICTION_SWEEP,
)
from eval.scenarios_robots import ROBOTS

__all__ = ["SCENARIOS", "Case", "Grid", "Scenario", "Sweep", "get_scenario"]

SCENARIOS: dict[str, Scenario] = {s.name: s for s in (DEFAULT, ELASTIC_PAPER, CASCADE_VARIANTS, DISCRETIZATION,
                                                      FRICTION_PAPER, FRICTION_BIGPUSH, FRICTION_SWEEP, *SWEEPS,
                                                      ENVELOPE_FRICTION_MAP, ENVELOPE_ELASTIC_MAP, BASIN,
                                                      DESIGNS_ELASTIC, DESIGNS_ELASTIC_MODEL, DESIGNS_FRICTION, DESIGNS_ROBOTS,
                                                      ROBOTS)}


def get_scenario(name: str) -> Scenario:
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}; available: {', '.join(sorted(SCENARIOS))}")
    return SCENARIOS[name]
