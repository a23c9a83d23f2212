r"""Grasp quality: rank and smallest singular value of G, Ferrari–Canny ε, friction margins.

Torque scaling. Forces [N] and torques [N m] do not share a unit, so the
measures that mix them (the singular values of G, the Ferrari–Canny ball) use
the scaled wrench :math:`(f, \tau / L)` with a characteristic length
:math:`L` [m] (argument ``length``). By default :math:`L` is the largest
distance of a contact from ``center``, so a torque of :math:`L` N m weighs as
much as a force of 1 N, and the measures do not change when the grasp is scaled
in size. ``length=1.0`` gives the raw G.

Ferrari–Canny ε (L1 metric). Each contact ``i`` can apply any non-negative
combination of the edges :math:`e_{ij}` of its inscribed friction pyramid
(:mod:`multifinger.grasp.friction_pyramid`), each scaled to unit normal
component. Their primitive wrenches are
:math:`w_{ij} = (e_{ij}, (p_i - c) \times e_{ij} / L)`, and

.. math::

    \varepsilon = \max\{ r : B(0, r) \subseteq \mathrm{conv}\{w_{ij}\} \},

the smallest scaled wrench norm that a total normal force
:math:`\sum_i f_{n,i} = 1` N can resist in the worst direction (computed with
scipy's ConvexHull: the smallest distance from the origin to a facet;
0 when the origin is not strictly inside, i.e. no force closure).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, QhullError

from multifinger.grasp import _validation as check
from multifinger.grasp.contact_frame import frames_of_unit_normals
from multifinger.grasp.friction_pyramid import pyramid_edges
from multifinger.grasp.grasp_matrix import grasp_matrix_of

log = logging.getLogger(__name__)

#: Singular values below this fraction of the largest count as zero.
RANK_TOLERANCE = 1e-9

_AXES = ("x", "y", "z")


def _length(points: NDArray, center: NDArray, length: float | None) -> float:
    if length is not None:
        return check.positive(length, "length", "[m]")
    radius = float(np.sqrt(((points - center) ** 2).sum(axis=1)).max())
    return radius if radius > 0.0 else 1.0


def _scaled_grasp_matrix(points: NDArray, center: NDArray, length: float) -> NDArray:
    g = grasp_matrix_of(points, center)
    g[3:] /= length
    return g


def _singular_values(g: NDArray) -> NDArray:
    s = np.linalg.svd(g, compute_uv=False)
    return np.concatenate([s, np.zeros(6 - s.size)]) if s.size < 6 else s


def min_singular_value(
    points: ArrayLike, center: ArrayLike | None = None, *, length: float | None = None
) -> float:
    """Smallest singular value of the torque-scaled grasp matrix.

    Args:
        points: (N, 3) contact points [m].
        center: Torque reference point [m]; None is the origin.
        length: Characteristic length L [m] dividing the torque rows; None
            is the largest contact distance from ``center``; 1.0 gives the raw G.

    Returns:
        sigma_6 of ``diag(I, I/L) G`` [dimensionless]; 0 when rank(G) < 6.
        It bounds the wrench a unit contact-force vector can produce in the
        worst direction.
    """
    p = check.vectors(points, "points", unit=" [m]")
    c = check.point(center)
    return float(_singular_values(_scaled_grasp_matrix(p, c, _length(p, c, length)))[5])


def primitive_wrenches(
    points: NDArray, normals: NDArray, mu: NDArray, facets: int, center: NDArray, length: float
) -> NDArray:
    """(k N, 6) scaled wrenches of the pyramid edges (unit normal component)."""
    frames = frames_of_unit_normals(normals)
    out = np.empty((points.shape[0] * facets, 6))
    for i in range(points.shape[0]):
        edges = pyramid_edges(float(mu[i]), facets) @ frames[i].T  # (k, 3) in the hand frame
        rows = slice(i * facets, (i + 1) * facets)
        out[rows, :3] = edges
        out[rows, 3:] = np.cross(points[i] - center, edges) / length
    return out


def _epsilon(wrenches: NDArray) -> float:
    if wrenches.shape[0] < 7:
        return 0.0
    try:
        hull = ConvexHull(wrenches)
    except QhullError:  # flat: the wrenches do not span R^6
        return 0.0
    return max(0.0, float(np.min(-hull.equations[:, -1])))


def ferrari_canny(
    points: ArrayLike,
    normals: ArrayLike,
    friction: ArrayLike,
    *,
    facets: int = 8,
    center: ArrayLike | None = None,
    length: float | None = None,
) -> float:
    """Ferrari–Canny ε (L1 metric) of a hard-finger grasp.

    Args:
        points: (N, 3) contact points [m].
        normals: (N, 3) normals pointing into the object (any nonzero length).
        friction: Coefficient of friction, scalar or (N,).
        facets: Edges of each inscribed friction pyramid (≥ 3).
        center: Torque reference point [m]; None is the origin.
        length: Torque scaling length L [m]; see the module docstring.

    Returns:
        ε ≥ 0: radius of the largest origin-centred ball of scaled wrenches
        ``(f [N], tau / L [N])`` inside the hull of the primitive wrenches;
        0 without force closure.
    """
    p = check.vectors(points, "points", unit=" [m]")
    n = check.unit_normals(normals, p.shape[0])
    mu = check.friction(friction, p.shape[0])
    k = check.facets(facets)
    c = check.point(center)
    return _epsilon(primitive_wrenches(p, n, mu, k, c, _length(p, c, length)))


def friction_margin(
    normals: ArrayLike, forces: ArrayLike, friction: ArrayLike, *, normalized: bool = False
) -> NDArray:
    r"""Margin of each contact force to the Coulomb cone (the true cone, not a pyramid).

    Args:
        normals: (N, 3) normals pointing into the object.
        forces: (N, 3) forces the fingertips exert on the object [N].
        friction: Coefficient of friction, scalar or (N,).
        normalized: If True, return the dimensionless margin
            :math:`(\mu f_n - \|f_t\|) / (\sqrt{1 + \mu^2}\,\|f\|)
            = \sin(\arctan\mu - \theta)`, with :math:`\theta` the angle between
            the force and the normal (0 for a zero force).

    Returns:
        (N,) :math:`\mu f_n - \|f_t\|` [N] (or the normalised margin):
        ≥ 0 inside the cone, < 0 for a force that would slip.
    """
    n = check.unit_normals(normals)
    f = check.vectors(forces, "forces", n.shape[0], " [N]")
    mu = check.friction(friction, n.shape[0])
    fn = np.einsum("ij,ij->i", f, n)
    ft = np.sqrt(np.maximum(np.einsum("ij,ij->i", f, f) - fn * fn, 0.0))
    margin = mu * fn - ft
    if not normalized:
        return margin
    norm = np.sqrt(np.einsum("ij,ij->i", f, f)) * np.sqrt(1.0 + mu * mu)
    return np.divide(margin, norm, out=np.zeros_like(margin), where=norm > 0.0)


@dataclass(frozen=True, eq=False)
class GraspAnalysis:
    """What a set of hard-finger contacts can do, from :func:`analyze_grasp`.

    Attributes:
        rank: Rank of the grasp matrix G (6 for a full grasp; 5 for two
            contacts or any collinear set; 3 for a single point).
        sigma_min: Smallest singular value of the torque-scaled G.
        epsilon: Ferrari–Canny ε (L1 metric), 0 without force closure.
        force_closure: True if the friction pyramids can resist every wrench
            (decided by linear programs, independently of ε).
        unresistable: Human-readable descriptions of the wrench directions the
            grasp cannot resist, e.g. ``"torque about the line through contacts
            0 and 1 ..."``; empty with force closure.
        null_directions: (6 - rank, 6) orthonormal basis ``u`` of the wrench
            directions G cannot produce at all: ``u @ G == 0``, so a wrench
            ``w`` with ``u @ w != 0`` cannot be applied by any contact forces.
        length: The torque scaling length L used [m].
    """

    rank: int
    sigma_min: float
    epsilon: float
    force_closure: bool
    unresistable: tuple[str, ...]
    null_directions: NDArray = field(repr=False)
    length: float


def _contacts_text(indices: list[int]) -> str:
    if len(indices) == 1:
        return f"contact {indices[0]}"
    return "contacts " + ", ".join(str(i) for i in indices[:-1]) + f" and {indices[-1]}"


def _vec_text(v: NDArray) -> str:
    return "(" + ", ".join(f"{x:.4g}" for x in v) + ")"


def _null_descriptions(points: NDArray, center: NDArray, null: NDArray, length: float) -> list[str]:
    """Describe the left null space of G: a line (dimension 1) or a point (dimension 3)."""
    tol = 1e-6 * length
    if null.shape[0] == 1:
        a, b = null[0, :3], null[0, 3:]
        d = b / np.linalg.norm(b)
        # u = (r x d, d) for any r on the line, so the line passes through c + d x a / |b|
        through = center + np.cross(b, a) / (b @ b)
        dist = np.linalg.norm(np.cross(points - through, d), axis=1)
        on = [i for i in range(points.shape[0]) if dist[i] <= tol]
        return [
            f"torque about the line through {_contacts_text(on)} "
            f"(direction {_vec_text(d)}, through {_vec_text(through)} m)"
        ]
    if null.shape[0] == 3:
        spread = np.linalg.norm(points - points[0], axis=1)
        on = [i for i in range(points.shape[0]) if spread[i] <= tol]
        return [f"any torque about the point of {_contacts_text(on)} {_vec_text(points[0])} m"]
    return [f"wrench direction {_vec_text(u)} (outside the range of G)" for u in null]


def _axis_descriptions(wrenches: NDArray) -> list[str]:
    """External unit wrenches along ±axes that no admissible contact forces balance."""
    out = []
    for k in range(6):
        for sign in (1.0, -1.0):
            target = np.zeros(6)
            target[k] = sign
            res = linprog(np.zeros(wrenches.shape[0]), A_eq=wrenches.T, b_eq=target,
                          bounds=(0.0, None), method="highs")  # fmt: skip
            if res.status == 2:  # infeasible: the contacts cannot exert +target
                kind, axis = ("force", "along") if k < 3 else ("torque", "about")
                s_ext = "-" if sign > 0 else "+"
                s_int = "+" if sign > 0 else "-"
                out.append(
                    f"external {kind} {axis} {s_ext}{_AXES[k % 3]} (the contacts cannot "
                    f"exert a {kind} {axis} {s_int}{_AXES[k % 3]})"
                )
            elif res.status != 0:
                log.warning("linear program for axis %d ended with status %d", k, res.status)
    return out


def analyze_grasp(
    points: ArrayLike,
    normals: ArrayLike,
    friction: ArrayLike,
    *,
    facets: int = 8,
    center: ArrayLike | None = None,
    length: float | None = None,
) -> GraspAnalysis:
    """Rank, quality and the unresistable wrenches of a hard-finger grasp.

    Args:
        points: (N, 3) contact points [m].
        normals: (N, 3) normals pointing into the object (any nonzero length).
        friction: Coefficient of friction, scalar or (N,).
        facets: Edges of each inscribed friction pyramid (≥ 3).
        center: Torque reference point [m]; None is the origin.
        length: Torque scaling length L [m]; None is the largest contact
            distance from ``center``.

    Returns:
        A :class:`GraspAnalysis`. Force closure is decided by twelve linear
        programs (the pyramids' wrench cone holds ±e_k for every axis k iff it
        is all of R^6); ε comes from the convex hull.

    Raises:
        ArgumentError: Invalid shapes or values.
    """
    p = check.vectors(points, "points", unit=" [m]")
    n = check.unit_normals(normals, p.shape[0])
    mu = check.friction(friction, p.shape[0])
    k = check.facets(facets)
    c = check.point(center)
    L = _length(p, c, length)
    g = _scaled_grasp_matrix(p, c, L)
    u, s, _ = np.linalg.svd(g, full_matrices=True)
    rank = int((s > RANK_TOLERANCE * s[0]).sum())
    null = u[:, rank:].T.copy()  # rows: null directions of the scaled G^T
    null[:, 3:] /= L  # back to unscaled covectors: (S u)^T G = 0
    null /= np.linalg.norm(null, axis=1, keepdims=True)
    wrenches = primitive_wrenches(p, n, mu, k, c, L)
    epsilon = _epsilon(wrenches)
    if rank < 6:
        unresistable = _null_descriptions(p, c, null, L)
    else:
        unresistable = _axis_descriptions(wrenches)
    sigma = float(np.concatenate([s, np.zeros(6)])[5])
    return GraspAnalysis(
        rank=rank,
        sigma_min=sigma,
        epsilon=epsilon,
        force_closure=not unresistable,
        unresistable=tuple(unresistable),
        null_directions=null,
        length=L,
    )


__all__ = [
    "GraspAnalysis",
    "analyze_grasp",
    "ferrari_canny",
    "friction_margin",
    "min_singular_value",
]
