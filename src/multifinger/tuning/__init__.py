"""Gain tuning by genetic algorithm (the paper's Section 3.3) for any scenario's gain set.

* :mod:`~multifinger.tuning.fitness`: the registered fitness functions,
  eq. (75) (:class:`Eq75Fitness`, :func:`score_series`), contact safety
  (:class:`ContactSafetyFitness`) and grasp (:class:`GraspFitness`), and the
  penalties.
* :mod:`~multifinger.tuning.gain_set`: :class:`GainSet`, the tuned dotted
  scenario fields and their bounds (:mod:`~multifinger.tuning.space`:
  :class:`GainSpace`, the four impedance gains).
* :mod:`~multifinger.tuning.faults`: robustness sets (:func:`robustness_set`).
* :mod:`~multifinger.tuning.objective`: :class:`TuningObjective` and
  :func:`evaluate_objective`, what the runners call.
* :mod:`~multifinger.tuning.evaluate`: :func:`evaluate_population` (the seam a
  batched simulator plugs into), :func:`evaluate_impedance` and :func:`score_run`.
* :mod:`~multifinger.tuning.ga`: :func:`tune` (pymoo GA, checkpoints, resume).
* :mod:`~multifinger.tuning.runners`: serial, process-pool and Dask evaluation.
* :mod:`~multifinger.tuning.cli`: the ``multifinger tune`` subcommand.

See ``docs/tuning.md``.
"""

from multifinger.tuning.evaluate import (
    TuningTarget,
    evaluate_impedance,
    evaluate_population,
    score_run,
    tuning_target,
)
from multifinger.tuning.faults import ROBUSTNESS_SETS, Fault, RobustnessSet, robustness_set
from multifinger.tuning.fitness import (
    FITNESS_FUNCTIONS,
    PENALTY,
    ContactSafetyFitness,
    ContactSafetyWeights,
    Eq75Fitness,
    FitnessFunction,
    FitnessWeights,
    GraspFitness,
    GraspWeights,
    Weights,
    divergence_penalty,
    fitness_function,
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
from multifinger.tuning.gain_set import GainSet
from multifinger.tuning.objective import TuningObjective, check_tuning_section, evaluate_objective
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
    "FITNESS_FUNCTIONS",
    "PAPER_GENERATIONS",
    "PAPER_POPULATION",
    "PENALTY",
    "REFERENCE_GAINS",
    "ROBUSTNESS_SETS",
    "ContactSafetyFitness",
    "ContactSafetyWeights",
    "DaskRunner",
    "Eq75Fitness",
    "Fault",
    "FitnessFunction",
    "FitnessWeights",
    "GainProblem",
    "GainSet",
    "GainSpace",
    "GraspFitness",
    "GraspWeights",
    "ProcessRunner",
    "RobustnessSet",
    "Runner",
    "RunnerError",
    "SerialRunner",
    "TuningError",
    "TuningInterrupted",
    "TuningObjective",
    "TuningResult",
    "TuningTarget",
    "Weights",
    "check_tuning_section",
    "divergence_penalty",
    "evaluate_impedance",
    "evaluate_objective",
    "evaluate_population",
    "fitness_function",
    "fitness_terms",
    "make_runner",
    "reference_fitness",
    "robustness_set",
    "score_run",
    "score_series",
    "tune",
    "tuning_target",
    "unstable_penalty",
]
