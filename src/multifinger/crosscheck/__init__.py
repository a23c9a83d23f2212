"""Cross-checks of our simulations against a second engine (MuJoCo).

:class:`MujocoGrasp` runs a scenario's own controller against MuJoCo's
physics; :func:`judge` gives both engines' runs the same verdict rule
(hold, slip, drop). See ``docs/crosscheck.md``.
"""

from multifinger.crosscheck.cross_check import CrossCheck, cross_check, our_grasp_run
from multifinger.crosscheck.grasp_run import GraspRun
from multifinger.crosscheck.mujoco_grasp import MujocoContact, MujocoGrasp, build_mujoco_model
from multifinger.crosscheck.verdict import GraspOutcome, Verdict, VerdictThresholds, judge

__all__ = [
    "CrossCheck",
    "GraspOutcome",
    "GraspRun",
    "MujocoContact",
    "MujocoGrasp",
    "Verdict",
    "VerdictThresholds",
    "build_mujoco_model",
    "cross_check",
    "judge",
    "our_grasp_run",
]
