"""Gain tuning by genetic algorithm (the paper's Section 3.3), with eq. (75) defined.

* :mod:`~multifinger.tuning.fitness`: :class:`FitnessWeights`, :func:`score_series`
  (eq. 75 of P runs from their arrays) and the penalties.
* :mod:`~multifinger.tuning.evaluate`: :func:`evaluate_population` (the seam a
  batched simulator plugs into) and :func:`score_run`.
* :mod:`~multifinger.tuning.ga`: :func:`tune` (pymoo GA, checkpoints, resume).
* :mod:`~multifinger.tuning.runners`: serial, process-pool and Dask evaluation.
* :mod:`~multifinger.tuning.cli`: the ``multifinger tune`` subcommand.

See ``docs/tuning.md``.
"""

from multifinger.tuning.evaluate import (
    TuningTarget,
    evaluate_population,
    score_run,
    tuning_target,
)
from multifinger.tuning.fitness import (
    PENALTY,
    FitnessWeights,
    divergence_penalty,
    fitness_terms,
    score_series,
    unstable_penalty,
)
from multifinger.tuning.ga import (
    CHECKPOINT_NAME,
    PAPER_GENERATIONS,
    PAPER_POPULATION,
    REFERENCE_GAINS,
    GainProblem,
    TuningError,
    TuningInterrupted,
    TuningResult,
    reference_fitness,
    tune,
)
from multifinger.tuning.runners import (
    DaskRunner,
    ProcessRunner,
    Runner,
    RunnerError,
    SerialRunner,
    make_runner,
)
from multifinger.tuning.space import DEFAULT_BOUNDS, GainSpace

__all__ = [
    "CHECKPOINT_NAME",
    "DEFAULT_BOUNDS",
    "PAPER_GENERATIONS",
    "PAPER_POPULATION",
    "PENALTY",
    "REFERENCE_GAINS",
    "DaskRunner",
    "FitnessWeights",
    "GainProblem",
    "GainSpace",
    "ProcessRunner",
    "Runner",
    "RunnerError",
    "SerialRunner",
    "TuningError",
    "TuningInterrupted",
    "TuningResult",
    "TuningTarget",
    "divergence_penalty",
    "evaluate_population",
    "fitness_terms",
    "make_runner",
    "reference_fitness",
    "score_run",
    "score_series",
    "tune",
    "tuning_target",
    "unstable_penalty",
]
