"""Grasp analysis and contact-force allocation for fingertip grasps.

Conventions (docs/grasp.md): hand base frame, SI units; ``points`` (N, 3)
contact points [m]; ``normals`` (N, 3) pointing into the object (normalised
here); forces (N, 3) are what the fingertips exert on the object [N]; a wrench
is (6,) = [force (3) [N]; torque about ``center`` (3) [N m]].
"""

from multifinger.grasp.allocate import allocate_forces
from multifinger.grasp.allocator import ALLOCATORS, ForceAllocator, make_allocator
from multifinger.grasp.contact_frame import contact_frames
from multifinger.grasp.force_check import DEFAULT_TOLERANCE, ForceCheck, check_forces
from multifinger.grasp.friction_pyramid import pyramid_edges, pyramid_facets
from multifinger.grasp.grasp_matrix import grasp_matrix
from multifinger.grasp.pinv_allocator import PinvAllocator
from multifinger.grasp.qp_allocator import DEFAULT_SOLVER, QPAllocator, installed_solvers
from multifinger.grasp.quality import (
    GraspAnalysis,
    analyze_grasp,
    ferrari_canny,
    friction_margin,
    min_singular_value,
)

__all__ = [
    "ALLOCATORS",
    "DEFAULT_SOLVER",
    "DEFAULT_TOLERANCE",
    "ForceAllocator",
    "ForceCheck",
    "Grasp",
    "GraspAnalysis",
    "PinvAllocator",
    "QPAllocator",
    "allocate_forces",
    "analyze_grasp",
    "check_forces",
    "contact_frames",
    "ferrari_canny",
    "friction_margin",
    "grasp_matrix",
    "installed_solvers",
    "make_allocator",
    "min_singular_value",
    "pyramid_edges",
    "pyramid_facets",
    "synthesize",
]

#: Grasp synthesis lives in :mod:`multifinger.synthesis` (it needs pink and coal);
#: it is re-exported here, imported on first use so that this package stays light.
_SYNTHESIS = ("Grasp", "synthesize")


def __getattr__(name: str) -> object:
    if name in _SYNTHESIS:
        import multifinger.synthesis as synthesis

        return getattr(synthesis, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
