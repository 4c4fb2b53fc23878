"""Evaluation cases and scenarios: what ``lc-eval`` runs.

A case is one (environment, keywords, controller, options) combination, run for a list of
seeds; a scenario is a named set of cases with the expectations it checks (:mod:`eval.expectations`:
checks of the per-case summary, means over seeds, that the runner evaluates and reports in
``summary.json``/``summary.md``). The named scenarios are in :mod:`eval.scenarios`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from eval.expectations import Expectation

__all__ = ["Case", "Grid", "Scenario", "Sweep"]


@dataclass(frozen=True)
class Case:
    """One evaluated configuration.

    Attributes:
        name: case name (unique in its scenario; part of the output contract).
        env_id: Gymnasium id.
        controller: registry name of the controller (``zero-residual``: the residual action
            a ≡ 0 on the residual environment ``env_id``).
        env_kwargs: keywords for ``gym.make``.
        controller_kwargs: overrides for ``baselines.make_controller``.
        record_hz: recorded samples per simulated second (metrics use the recorded series).
        sweep_value: the swept parameter's value, in a sweep scenario.
        group: the line this case belongs to in a sweep plot, or the map in a grid scenario
            (default: the controller).
        policy_dir: an ``lc-train`` run directory: the case runs that trained policy (on the
            residual environment ``env_id``) instead of a registry controller.
        grid_value: the (x, y) point of a grid scenario.
        design: the design the case evaluates (e.g. ``elastic-lc+residual``), in a comparison
            of designs; recorded in every episode.
        condition: the imperfection condition (:mod:`baselines.conditions`) it runs under;
            recorded in every episode.
        floquet: whether the Floquet phase of a scenario that has one estimates this case's
            return map (its episodes carry the reason where not).
    """

    name: str
    env_id: str
    controller: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    controller_kwargs: dict[str, Any] = field(default_factory=dict)
    record_hz: float = 1000.0
    sweep_value: float | None = None
    group: str | None = None
    policy_dir: str | None = None
    grid_value: tuple[float, float] | None = None
    design: str | None = None
    condition: str | None = None
    floquet: bool = True

    @property
    def label(self) -> str:
        return self.group or self.controller


@dataclass(frozen=True)
class Sweep:
    """A scenario whose cases vary one parameter: plotted as metric against parameter
    (on log-log axes with ``log``)."""

    parameter: str
    metrics: tuple[str, ...]
    log: bool = False


@dataclass(frozen=True)
class Grid:
    """A scenario whose cases cover a grid of two parameters: one map per group (success
    fraction ``cycle_reached`` and the relative energy error), and the success boundaries of
    all groups overlaid."""

    x_parameter: str
    y_parameter: str
    x_log: bool = False
    y_log: bool = False


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    cases: tuple[Case, ...]
    episodes: int = 1
    expectations: tuple[Expectation, ...] = ()
    sweep: Sweep | None = None
    grid: Grid | None = None
    #: compute Floquet multipliers (off for maps of hundreds of cases: their runs decide success)
    floquet: bool = True
    #: the first seed when the command line gives none (e.g. seeds no training run used)
    first_seed: int = 0
    #: one figure per case with its energy, its constraint and a frame of the arm (robot scenarios)
    robot_figures: bool = False
    #: what a reader of the table should know (a case that fails by design), printed under it
    notes: tuple[str, ...] = ()
    #: (case, the case it is compared with): the summary gives the per-start ratios of each
    #: case's energy error to that of its reference (a residual policy and its base)
    references: tuple[tuple[str, str], ...] = ()
