"""The GA's fitness functions, one per file, registered by name (``--fitness NAME``).

* :mod:`~multifinger.tuning.fitness.fitness_function`: the base class
  :class:`FitnessFunction`, :class:`Weights`, the registry
  :data:`FITNESS_FUNCTIONS` and :func:`fitness_function`.
* :mod:`~multifinger.tuning.fitness.eq75`: the paper's eq. (75) (``eq75``),
  :func:`score_series` and its weights :class:`FitnessWeights`.
* :mod:`~multifinger.tuning.fitness.contact_safety`: impact speed, force
  overshoot and settling (``contact-safety``).
* :mod:`~multifinger.tuning.fitness.grasp_hold`: object error, slip and
  friction margin, a drop as a penalty (``grasp``).
* :mod:`~multifinger.tuning.fitness.penalties`: the finite penalties of runs
  no fitness can score normally.

A new fitness is one file here, imported below (see
:mod:`~multifinger.tuning.fitness.fitness_function`). Every definition is in
``docs/tuning.md``.
"""

from multifinger.tuning.fitness.contact_safety import (
    ContactSafetyFitness,
    ContactSafetyWeights,
    ContactTerms,
    contact_safety_score,
    contact_terms,
    run_contact_terms,
)
from multifinger.tuning.fitness.eq75 import (
    HOLD_TOLERANCE,
    Eq75Fitness,
    FitnessWeights,
    fitness_terms,
    joint_terms,
    score_series,
)
from multifinger.tuning.fitness.fitness_function import (
    FITNESS_FUNCTIONS,
    FitnessFunction,
    Weights,
    fitness_function,
)
from multifinger.tuning.fitness.grasp_hold import (
    GraspFitness,
    GraspWeights,
    grasp_score,
    grasp_terms,
)
from multifinger.tuning.fitness.penalties import (
    PENALTY,
    REFUSED_PENALTY,
    contact_penalty,
    divergence_penalty,
    drop_penalty,
    unstable_penalty,
)

__all__ = [
    "FITNESS_FUNCTIONS",
    "HOLD_TOLERANCE",
    "PENALTY",
    "REFUSED_PENALTY",
    "ContactSafetyFitness",
    "ContactSafetyWeights",
    "ContactTerms",
    "Eq75Fitness",
    "FitnessFunction",
    "FitnessWeights",
    "GraspFitness",
    "GraspWeights",
    "Weights",
    "contact_penalty",
    "contact_safety_score",
    "contact_terms",
    "divergence_penalty",
    "drop_penalty",
    "fitness_function",
    "fitness_terms",
    "grasp_score",
    "grasp_terms",
    "joint_terms",
    "run_contact_terms",
    "score_series",
    "unstable_penalty",
]
