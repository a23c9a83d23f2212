"""Reference model of the paper's planar fingers: closed-form numpy, no Pinocchio.

Used by the tests and the docs as an independent check of the main model.
:mod:`~multifinger.reference.appendix_a` holds the corrected dynamics of
Appendix A, :mod:`~multifinger.reference.kinematics` eqs. (2)–(8). All units SI.
"""

from __future__ import annotations

from multifinger.reference.appendix_a import (
    DEFAULT_GRAVITY,
    PAPER_FINGER,
    PAPER_PALM_HEIGHT,
    PAPER_PALM_LENGTH,
    PAPER_PALM_WIDTH,
    STANDARD_GRAVITY,
    PlanarFingerParams,
    coriolis_matrix,
    coriolis_vector,
    gravity_vector,
    inverse_dynamics,
    mass_matrix,
    printed_mass_matrix,
)
from multifinger.reference.kinematics import (
    Elbow,
    fingertip_jacobian,
    fingertip_transform,
    inverse_kinematics,
    paper_ik_printed,
    reachable_phi_intervals,
    solve_planar_3r,
)

__all__ = [
    "DEFAULT_GRAVITY",
    "PAPER_FINGER",
    "PAPER_PALM_HEIGHT",
    "PAPER_PALM_LENGTH",
    "PAPER_PALM_WIDTH",
    "STANDARD_GRAVITY",
    "Elbow",
    "PlanarFingerParams",
    "coriolis_matrix",
    "coriolis_vector",
    "fingertip_jacobian",
    "fingertip_transform",
    "gravity_vector",
    "inverse_dynamics",
    "inverse_kinematics",
    "mass_matrix",
    "paper_ik_printed",
    "printed_mass_matrix",
    "reachable_phi_intervals",
    "solve_planar_3r",
]
