"""Grasp synthesis: find fingertip grasps of any hand on an object (``docs/synthesis.md``).

:func:`synthesize` returns the best :class:`Grasp` (contacts, normals, the
grasp and pre-grasp configurations within the joint limits, quality figures)
or raises :class:`~multifinger.exceptions.GraspNotFoundError` naming the
requirement that failed.
"""

from multifinger.synthesis.candidates import PosedObject, seed_points
from multifinger.synthesis.collision import CollisionScene, HandCollision
from multifinger.synthesis.grasp import Grasp
from multifinger.synthesis.ik import TipIK
from multifinger.synthesis.ranking import RANK_KEY, GraspQuality, LoadCheck
from multifinger.synthesis.search import collision_for, synthesize, synthesize_ranked

__all__ = [
    "RANK_KEY",
    "CollisionScene",
    "Grasp",
    "GraspQuality",
    "HandCollision",
    "LoadCheck",
    "PosedObject",
    "TipIK",
    "collision_for",
    "seed_points",
    "synthesize",
    "synthesize_ranked",
]
