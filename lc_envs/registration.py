"""Plants and their registration with Gymnasium.

A plant is declared once, as a :class:`Plant`: its id, the environment class that simulates
it and the keywords that make it this plant, its episode length, the controllers that apply
to it with their default gains, the imperfection conditions it is compared under, and the
defaults of its residual-RL environment. :func:`register_plant` registers both of its ids:

- ``<namespace>/X-v0``, the plant itself;
- ``<namespace>/XResidual-v0``, the same plant with a residual action on top of its analytic
  controller (:mod:`baselines.residual`), registered with a string entry point so that
  importing ``lc_envs`` does not import the controllers (the package layers: ``lc_envs`` ←
  ``baselines`` ← ``eval`` ← ``train``).

The environment classes do not know their ids: a controller finds the plant of an
environment through the id that ``gym.make`` gives it (:func:`plant_of`). The shipped plants
are declared in :mod:`lc_envs.plants`; a new one needs a :class:`Plant` and a call of
:func:`register_plant`, nothing else (``tests/test_new_plant.py``).
"""

from __future__ import annotations

import dataclasses
import importlib
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
from gymnasium.envs.registration import load_env_creator, register, registry

__all__ = ["PLANTS", "EpisodeLengthWarning", "Plant", "import_packages", "make_env", "make_plant", "plant_id", "plant_of",
           "register_plant", "residual_id"]

#: the residual ids' entry point, in the layer above (found by name, as Gymnasium does)
_RESIDUAL_ENTRY_POINT = "baselines.residual:make_residual_env"


class _EntryPoint:
    """The entry point of one registered id: its plant fixed, so that no keyword of gym.make
    can name another plant (a ``plant_id`` given there is an unknown keyword of the plant)."""

    def __init__(self, plant_id: str, residual: bool):
        self.plant_id, self.residual = plant_id, residual

    def __call__(self, **kwargs: Any) -> gym.Env:
        if self.residual:
            return load_env_creator(_RESIDUAL_ENTRY_POINT)(self.plant_id, **kwargs)
        return make_plant(self.plant_id, **kwargs)

    def __repr__(self) -> str:
        return f"{'make_residual_env' if self.residual else 'make_plant'}({self.plant_id!r}, ...)"


@dataclasses.dataclass(frozen=True)
class Plant:
    """The declaration of a plant.

    Attributes:
        id: the Gymnasium id, ``"<namespace>/<Name>-v<k>"``.
        env_class: ``"module:Class"`` of the environment (a :class:`~lc_envs.base_env.LimitCycleEnv`).
        max_episode_steps: steps of an episode at the default keywords (``gym.make``'s
            ``TimeLimit``; the environments also end their episodes themselves).
        kwargs: environment keywords that make the class this plant (an MJCF file, a
            desired configuration); ``gym.make`` keywords override them.
        controllers: controller name -> its default gains for this plant (keywords of the
            controller's gains class, :mod:`baselines.gains`), or a function of the
            environment and the controller's own model (a ``RigidBodyModel``) that returns
            them (for a plant whose robot is a keyword).
        conditions: the names of the imperfection conditions the designs are compared under
            on this plant (:mod:`baselines.conditions`), ``"nominal"`` first.
        residual_base: the controller the residual id puts the agent's action on.
        residual_scale: default residual scale [N m] at |a| = 1, by where the residual acts:
            ``"motor"`` (added to the motor torques) and ``"link"`` (added to the base's link torque).
        residual_max_episode_steps: agent steps of a residual episode at its default keywords.
        constraint_unit: the units of the constraint coordinates x, for tables (``"rad"`` for
            joint couplings, ``"m, rad"`` for a position and an angle).
    """

    id: str
    env_class: str
    max_episode_steps: int
    controllers: Mapping[str, Mapping[str, Any] | Callable[[gym.Env, Any], Mapping[str, Any]]]
    conditions: tuple[str, ...] = ("nominal",)
    kwargs: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    residual_base: str | None = None
    residual_scale: Mapping[str, float] = dataclasses.field(default_factory=dict)
    residual_max_episode_steps: int = 1_000
    constraint_unit: str = "rad"

    def __post_init__(self):
        if not isinstance(self.id, str) or "/" not in self.id or not self.id.rsplit("-v", 1)[-1].isdigit():
            raise ValueError(f"Plant id must look like 'namespace/Name-v0', got {self.id!r}")
        if not isinstance(self.max_episode_steps, int) or self.max_episode_steps < 1:
            raise ValueError(f"Plant max_episode_steps must be an integer >= 1, got {self.max_episode_steps!r}")
        if self.residual_base is not None and self.residual_base not in self.controllers:
            raise ValueError(f"Plant residual_base {self.residual_base!r} is not among its controllers "
                             f"({', '.join(self.controllers)})")

    @property
    def residual_id(self) -> str:
        """The id of the residual environment on this plant."""
        name, version = self.id.rsplit("-v", 1)
        return f"{name}Residual-v{version}"


#: plant id -> declaration, in the order of registration (tables and benchmarks list them so)
PLANTS: dict[str, Plant] = {}


class EpisodeLengthWarning(UserWarning):
    """An environment whose keywords give longer episodes than its id's ``max_episode_steps``.

    ``gym.make`` wraps every id in ``TimeLimit(max_episode_steps)``, which would end such an
    episode early: pass ``max_episode_steps`` (the new count, or -1, since the environments
    end their episodes themselves) to ``gym.make``.
    """


def register_plant(plant: Plant) -> None:
    """Declare a plant and register its plant and residual ids with Gymnasium (idempotent for
    the same declaration).

    Raises:
        ValueError: for an id declared before with another declaration.
    """
    if not isinstance(plant, Plant):
        raise TypeError(f"register_plant takes a Plant, got {plant!r}")
    known = PLANTS.get(plant.id)
    if known is not None and known != plant:
        raise ValueError(f"plant {plant.id!r} is already declared differently")
    PLANTS[plant.id] = plant
    if plant.id not in registry:
        register(id=plant.id, entry_point=_EntryPoint(plant.id, residual=False),
                 max_episode_steps=plant.max_episode_steps)
    if plant.residual_base is not None and plant.residual_id not in registry:
        register(id=plant.residual_id, entry_point=_EntryPoint(plant.id, residual=True),
                 max_episode_steps=plant.residual_max_episode_steps)


def import_packages(names: Sequence[str]) -> None:
    """Import the modules ``names`` (packages that declare plants with :func:`register_plant`,
    as rl-zoo3's ``--gym-packages``), each once per process.

    Raises:
        ValueError: naming a module that does not import, and why.
    """
    for name in names:
        try:
            importlib.import_module(name)
        except Exception as err:  # whatever the module raises on import is the user's to see
            raise ValueError(f"--gym-packages: cannot import {name!r}: {type(err).__name__}: {err}") from None


def make_plant(plant_id: str, /, **kwargs: Any) -> gym.Env:
    """The registered entry point of a plant id: its environment class with the declared
    keywords updated by ``kwargs``; warns (:class:`EpisodeLengthWarning`) when the keywords
    give longer episodes than the id's ``max_episode_steps``."""
    plant = PLANTS[plant_id]
    env = load_env_creator(plant.env_class)(**{**plant.kwargs, **kwargs})
    check_episode_steps(plant_id, env.episode_steps, plant.max_episode_steps)
    return env


def check_episode_steps(env_id: str, steps: int, registered: int) -> None:
    """Warn (:class:`EpisodeLengthWarning`) if ``steps`` exceeds ``registered``."""
    if steps > registered:
        warnings.warn(EpisodeLengthWarning(
            f"{env_id}: these keywords give episodes of {steps} steps, but gym.make's TimeLimit ends them after "
            f"max_episode_steps = {registered}; pass max_episode_steps={steps} (or -1) to gym.make"), stacklevel=4)


def residual_id(env_id: str) -> str:
    """The residual id of a plant id (a residual id is returned as it is).

    Raises:
        ValueError: for an id that is neither.
    """
    try:
        plant = PLANTS[plant_id(env_id)]
    except ValueError:
        raise ValueError(f"no residual environment for {env_id!r}; plants: {', '.join(PLANTS)}") from None
    if plant.residual_base is None:
        raise ValueError(f"{plant.id} declares no residual environment (residual_base)")
    return plant.residual_id


def plant_id(env_id: str) -> str:
    """The plant id of a plant or residual id.

    Raises:
        ValueError: for an id that is neither.
    """
    for plant in PLANTS.values():
        if env_id in (plant.id, plant.residual_id):
            return plant.id
    raise ValueError(f"{env_id!r} is not an lc_envs environment; plants: {', '.join(PLANTS)} (a plant your own "
                     f"package declares: import it first, lc-eval/lc-train --gym-packages PACKAGE)")


def plant_of(env: gym.Env) -> Plant:
    """The declaration of the plant an environment (wrapped or not, plant or residual)
    simulates, from the id ``gym.make`` gave it.

    Raises:
        TypeError: for an environment not made by ``gym.make`` from a declared id.
    """
    spec = getattr(getattr(env, "unwrapped", None), "spec", None)
    try:
        return PLANTS[plant_id(spec.id)]
    except (AttributeError, ValueError):
        raise TypeError(f"needs an lc_envs environment made by gym.make from a declared plant id "
                        f"({', '.join(PLANTS)}), got {env!r}") from None


def make_env(env_id: str, **kwargs) -> gym.Env:
    """``gym.make(env_id, **kwargs)`` without Gymnasium's ``TimeLimit``: the environment ends
    its episodes itself, after ``episode_seconds`` whatever the keywords (what the harness
    and the training runs use)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EpisodeLengthWarning)
        return gym.make(env_id, max_episode_steps=-1, **kwargs)
