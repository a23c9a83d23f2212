"""The base class of every GA fitness, its weights, and the registry that names them.

A fitness turns one finished run of a scenario into one number, lower is
better. The evaluator (:mod:`multifinger.tuning.objective`) handles what no
fitness scores itself: gains that break eq. (74), values the scenario
refuses, runs that diverge (:mod:`~multifinger.tuning.fitness.penalties`).
Adding a fitness is one file in this folder, imported from its
``__init__``::

    @dataclass(frozen=True)
    class MyWeights(Weights):
        error: float = 1.0  # per mm

    class MyFitness(FitnessFunction):
        name = "my-fitness"          # registers it: --fitness my-fitness
        weights_type = MyWeights
        label = "fitness, my definition"

        def check(self, scenario): ...
        def terms(self, scenario, result): ...
        def score(self, scenario, result): ...
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from multifinger.exceptions import SpecError
from multifinger.registry import Registry

if TYPE_CHECKING:
    from multifinger.scenarios import Scenario
    from multifinger.simulation import BatchResult, SimulationResult

#: Fitness classes by name (filled as the subclasses are defined).
FITNESS_FUNCTIONS: Registry[type[FitnessFunction]] = Registry("fitness function", key="fitness")


@dataclass(frozen=True)
class Weights:
    """Base of the weights of a fitness: every field a finite number >= 0.

    Raises:
        SpecError: Naming ``weights.<name>`` for a value that is not a finite
            number >= 0.
    """

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
                or value < 0
            ):
                raise SpecError(f"weights.{name}", value, "must be a finite number >= 0")
            object.__setattr__(self, name, float(value))

    def as_dict(self) -> dict[str, float]:
        """Weight name -> value."""
        return asdict(self)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], fitness: str) -> Weights:
        """Weights from ``name -> value``; names not given keep their defaults.

        Raises:
            SpecError: Naming ``weights.<name>`` for a name the fitness does
                not have (listing its weights) or a bad value.
        """
        names = [f.name for f in dataclasses.fields(cls)]
        for key, value in values.items():
            if key not in names:
                raise SpecError(
                    f"weights.{key}",
                    value,
                    f"is not a weight of the {fitness} fitness; its weights: {', '.join(names)}",
                )
        return cls(**dict(values))


def requested_span(result: SimulationResult) -> float:
    """The time span [s] a run was asked for: ``t[-1] - t[0]``, or the full run's if stopped early.

    A run stopped by a :class:`~multifinger.simulation.StopCondition` holds
    fewer samples; its span is that of the run it would have been
    (``round(requested / dt)`` steps of ``dt``, as :meth:`Simulator.run`
    samples it), so a score that depends on the duration is the same.
    """
    stopped = result.stopped_early
    if stopped is None:
        return float(result.t[-1] - result.t[0])
    dt = float(result.metadata["dt"])
    return round(float(stopped["requested_duration"]) / dt) * dt


class FitnessFunction(ABC):
    """Base class: scores finished runs of a scenario (lower is better).

    Subclasses set :attr:`name` (which registers them in
    :data:`FITNESS_FUNCTIONS`), :attr:`weights_type` and :attr:`label`, and
    implement :meth:`check`, :meth:`terms` and :meth:`score`. Instances are
    immutable values: equal when of the same class with equal weights, and
    picklable (they travel to worker processes and into checkpoints).

    Args:
        weights: The weights (default: :attr:`weights_type`'s defaults), an
            instance of :attr:`weights_type` or a mapping ``name -> value``.

    Raises:
        SpecError: Naming ``weights`` (weights of another fitness) or
            ``weights.<name>`` (an unknown name or a bad value).
    """

    #: Registry name (``--fitness NAME``); empty for abstract classes.
    name: ClassVar[str] = ""
    #: The frozen dataclass of the weights (a :class:`Weights` subclass).
    weights_type: ClassVar[type[Weights]] = Weights
    #: What the fitness is, for plot axes.
    label: ClassVar[str] = "fitness"
    #: Whether a run that drops its object scores the same whatever follows
    #: the drop, so that the evaluator may stop it there
    #: (:class:`~multifinger.simulation.ObjectDropped`); :meth:`score` must
    #: then read the run's duration as asked, :func:`requested_span`.
    stops_on_drop: ClassVar[bool] = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("name"):
            FITNESS_FUNCTIONS.register(cls.name)(cls)

    def __init__(self, weights: Weights | Mapping[str, Any] | None = None) -> None:
        if weights is None:
            w = self.weights_type()
        elif isinstance(weights, self.weights_type):
            w = weights
        elif isinstance(weights, Mapping):
            w = self.weights_type.from_mapping(weights, self.name)
        else:
            names = ", ".join(f.name for f in dataclasses.fields(self.weights_type))
            raise SpecError(
                "weights",
                weights,
                f"must be {self.weights_type.__name__} or a mapping of the {self.name} "
                f"fitness's weights ({names})",
            )
        self.weights = w

    def __eq__(self, other: object) -> bool:
        return type(self) is type(other) and self.weights == other.weights  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return hash((type(self).__name__, tuple(self.weights.as_dict().items())))

    def __repr__(self) -> str:
        weights = ", ".join(f"{k}={v:g}" for k, v in self.weights.as_dict().items())
        return f"{self.name}({weights})"

    def describe(self) -> dict[str, Any]:
        """JSON form: ``name`` and ``weights``."""
        return {"name": self.name, "weights": self.weights.as_dict()}

    @abstractmethod
    def check(self, scenario: Scenario) -> None:
        """Raise :class:`~multifinger.exceptions.SpecError` if it cannot score ``scenario``."""

    @abstractmethod
    def terms(self, scenario: Scenario, result: SimulationResult) -> dict[str, Any]:
        """The unweighted terms of one run, for reports (JSON-ready; inf allowed)."""

    @abstractmethod
    def score(self, scenario: Scenario, result: SimulationResult) -> float:
        """The fitness of one finished run of ``scenario``: a finite number."""

    def batchable(self, scenario: Scenario) -> bool:
        """Whether :meth:`score_batch` scores lockstep runs of ``scenario`` (default False)."""
        return False

    def score_batch(self, scenario: Scenario, batch: BatchResult, gains: np.ndarray) -> np.ndarray:
        """Fitness of the lockstep runs of ``batch`` (rows of impedance ``gains``).

        Only called where :meth:`batchable` is True; a fitness that scores
        only single runs leaves both as they are. Diverged rows are ignored
        (the evaluator scores them).
        """
        raise NotImplementedError(f"{type(self).__name__} scores single runs only")


def fitness_function(
    name: str | FitnessFunction = "eq75", weights: Weights | Mapping[str, Any] | None = None
) -> FitnessFunction:
    """The fitness registered as ``name`` with ``weights`` (an instance passes through).

    Raises:
        SpecError: Naming ``fitness`` for an unknown name (listing the
            registered ones), or as :class:`FitnessFunction` for the weights.
    """
    if isinstance(name, FitnessFunction):
        if weights is not None:
            return type(name)(weights)
        return name
    return FITNESS_FUNCTIONS.get(name, "fitness")(weights)


__all__ = [
    "FITNESS_FUNCTIONS",
    "FitnessFunction",
    "Weights",
    "fitness_function",
    "requested_span",
]
