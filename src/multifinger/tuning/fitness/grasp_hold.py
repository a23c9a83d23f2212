r"""A grasp fitness: how well the fingertips hold the object (``grasp``).

.. math::
    J = w_p\,e_p + w_r\,e_r + w_s\,s + w_m\,(1 - m)

from the run's object summary (:func:`multifinger.metrics.object_hold.object_summary`,
definitions in ``docs/grasping.md``; ``docs/tuning.md`` repeats them):

* :math:`e_p` = ``object.max_position_error_mm``: the largest distance of the
  object's centre from its target over the run [mm];
* :math:`e_r` = ``object.max_orientation_error_deg``: the largest rotation
  from the target orientation [deg];
* :math:`s` = ``contacts.max_slip_mm``: the longest path a fingertip slid over
  the object's surface while touching [mm];
* :math:`m` = ``contacts.min_friction_margin``: the smallest normalised
  margin of a touching fingertip's force to the plant's true friction cone,
  :math:`\sin(\arctan\mu - \theta)` (< 1; 0 on the cone, < 0 outside), so
  :math:`1 - m \ge 0` shrinks as the forces move inside their cones.

A run that **drops** the object (``object.dropped``: farther than 3 cm from
its target at some sample, or no fingertip touching at the end) scores
:func:`~multifinger.tuning.fitness.penalties.drop_penalty` of its drop time
:math:`t_d` = ``object.drop_time_s`` (:func:`~multifinger.metrics.object_hold.drop_time`:
the first sample beyond 3 cm, else the last sample at which a fingertip
touched, :math:`t_0` if none ever did).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from multifinger.exceptions import SpecError
from multifinger.metrics.object_hold import object_summary
from multifinger.tuning.fitness.fitness_function import FitnessFunction, Weights, requested_span
from multifinger.tuning.fitness.penalties import drop_penalty

if TYPE_CHECKING:
    from multifinger.scenarios import Scenario
    from multifinger.simulation import SimulationResult


@dataclass(frozen=True)
class GraspWeights(Weights):
    """Weights of the grasp fitness (each default makes one "unit of harm" 1).

    Args:
        position: :math:`w_p`, per mm of the largest object position error (1 mm -> 1).
        orientation: :math:`w_r`, per degree of the largest orientation error (10 deg -> 1).
        slip: :math:`w_s`, per mm of the longest fingertip slip (1 mm -> 1).
        friction_margin: :math:`w_m`, per unit of :math:`1 - m` (0.1 of margin -> 1).
    """

    position: float = 1.0
    orientation: float = 0.1
    slip: float = 1.0
    friction_margin: float = 10.0


def grasp_terms(scenario: Scenario, result: SimulationResult) -> dict[str, Any]:
    """The unweighted terms of one run: the object summary's four, ``dropped``, ``drop_time_s``."""
    friction = float(getattr(scenario.contact, "friction", 0.0))
    summary = object_summary(result, scenario.object_target(), friction)
    obj, contacts = summary["object"], summary["contacts"]
    return {
        "dropped": obj["dropped"],
        "drop_time_s": obj["drop_time_s"],
        "max_position_error_mm": obj["max_position_error_mm"],
        "max_orientation_error_deg": obj["max_orientation_error_deg"],
        "max_slip_mm": contacts["max_slip_mm"],
        "min_friction_margin": contacts["min_friction_margin"],
    }


def grasp_score(terms: dict[str, Any], duration: float, weights: GraspWeights) -> float:
    """The fitness of one run from :func:`grasp_terms`."""
    if terms["dropped"]:
        return drop_penalty(terms["drop_time_s"], duration)
    margin = terms["min_friction_margin"]
    return (
        weights.position * terms["max_position_error_mm"]
        + weights.orientation * terms["max_orientation_error_deg"]
        + weights.slip * terms["max_slip_mm"]
        + weights.friction_margin * (1.0 - margin)
    )


class GraspFitness(FitnessFunction):
    """Object error, slip and friction margin, a drop as a penalty (``--fitness grasp``).

    Args:
        weights: :class:`GraspWeights` or a mapping.
    """

    name = "grasp"
    weights_type = GraspWeights
    label = "fitness, grasp"
    weights: GraspWeights
    stops_on_drop = True  # a drop scores drop_penalty(drop time) whatever follows

    def check(self, scenario: Scenario) -> None:
        """Raise SpecError naming ``object`` for a scenario without a free object."""
        if scenario.object is None:
            raise SpecError(
                "object",
                None,
                "the grasp fitness scores a held object: the scenario needs an [object] "
                "(with a [grasp] controller); for a fingertip approach use --fitness eq75 "
                "or contact-safety",
            )

    def terms(self, scenario: Scenario, result: SimulationResult) -> dict[str, Any]:
        """:func:`grasp_terms` (JSON-ready)."""
        return grasp_terms(scenario, result)

    def score(self, scenario: Scenario, result: SimulationResult) -> float:
        """The fitness of one run."""
        return grasp_score(grasp_terms(scenario, result), requested_span(result), self.weights)


__all__ = ["GraspFitness", "GraspWeights", "grasp_score", "grasp_terms"]
