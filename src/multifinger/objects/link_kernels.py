r"""Compiled contacts of the fingers' links (capsules) against the free object.

A finger link is a **capsule**: a segment :math:`[a, b]` fixed to a joint, with
a radius :math:`r` (:class:`~multifinger.simulation.link_contacts.LinkContacts`
builds them from the hand's collision geometry). Against the object's convex
shape it touches where the segment comes closest to the surface:

* the object's signed distance :math:`d(x)` (negative inside) is a convex
  function of :math:`x` for every convex shape (sphere, box, cylinder,
  capsule, convex mesh), so along the segment :math:`f(t) = d(a + t(b - a))`,
  :math:`t \in [0, 1]`, is convex and has one minimum (or a flat set of
  them, e.g. a segment parallel to a face): a sphere's is in closed form
  (the segment's point nearest the centre), the others' by a golden-section
  search of :data:`GOLDEN_ITERATIONS` steps over :math:`[0, 1]`, which
  brackets the minimiser to :math:`0.618^{40} \approx 4.4\cdot10^{-9}` of
  the segment (for a 3 cm phalanx 1.3e-10 m, and the distance's error is at
  most that, a kink of :math:`f` included: :math:`|f'| \le |b - a|`);
* where :math:`f` is flat (a segment along a face, or inside a box), the
  middle of the interval where :math:`f \le \min f + 10^{-9}` m (found by
  bisection on each side): a line contact is pushed at its middle, and the
  distance is off by at most that :data:`FLAT_TOLERANCE`;
* the capsule is then the sphere of radius :math:`r` centred at that point
  :math:`x_s`: the penetration :math:`\delta = r - d(x_s)`, the object's
  surface point :math:`c` nearest :math:`x_s` and the outward normal
  :math:`n` there (:func:`~multifinger.objects.kernels.closest_surface`).

One contact point per capsule: a capsule lying along a face (a line
contact) is pushed at one point of the flat set, with the whole line's
penalty force; its moment about the capsule's axis is not distributed.

The force acts at :math:`c` on both bodies (the link's material point there,
through its Jacobian :math:`J_c = J_{lin} - [c]_\times J_{ang}` from the
world-frame joint Jacobian Pinocchio's ``computeJointJacobians`` leaves in
``data.J``; the object's :math:`v + \omega\times(c - p)`), so the two receive
equal and opposite forces at the same point, and the law is the fingertips':
:func:`~multifinger.objects.kernels.coulomb_point` with one slip spring per
capsule, and its derivatives :math:`K, D` for the implicit step.

A broad phase costs each capsule far from the object a distance between two
bounding spheres only: the capsule's (centre the segment's midpoint,
radius :math:`|b - a|/2 + r`) and the object's
(:attr:`~multifinger.objects.RigidObject.bounding_radius`); one that passes
is ruled out by the distance at its segment's middle when that exceeds half
the segment plus the radius (the distance is 1-Lipschitz), before any search.
"""

from __future__ import annotations

import math

import numpy as np

from multifinger.jit import jit, jit_inline
from multifinger.objects.kernels import SPHERE, closest_surface, coulomb_point

#: Golden-section steps along a capsule's segment (see the module docstring).
GOLDEN_ITERATIONS = 40
#: How far above the minimum distance [m] the points of a flat set lie.
FLAT_TOLERANCE = 1e-9
#: Bisection steps finding each end of the flat set.
FLAT_ITERATIONS = 32
#: Floats per capsule in the packed link table: joint index, a (3), b (3) in
#: the joint's frame [m], radius [m], half the segment's length [m].
LINK_WIDTH = 9
_INV_PHI = 0.5 * (math.sqrt(5.0) - 1.0)


@jit
def _distance(shape, x, y, z):  # pragma: no cover - compiled
    """The signed distance of a body-frame point to the surface [m] (a compiled call)."""
    return closest_surface(shape, x, y, z)[0]


@jit
def _surface(shape, x, y, z):  # pragma: no cover - compiled
    """:func:`~multifinger.objects.kernels.closest_surface` as a compiled call.

    (Inlining the shapes' branches at every call site of the searches below
    made the kernels take minutes to compile.)
    """
    return closest_surface(shape, x, y, z)


@jit_inline
def _flat_edge(shape, ax, ay, az, ux, uy, uz, end, inside, level):  # pragma: no cover
    """Where ``{t: d(a + t u) <= level}`` ends towards ``end`` (0 or 1), from ``inside`` in it.

    ``end`` itself when it lies in the set; else bisection (:data:`FLAT_ITERATIONS`).
    """
    if _distance(shape, ax + end * ux, ay + end * uy, az + end * uz) <= level:
        return end
    out = end
    for _ in range(FLAT_ITERATIONS):
        mid = 0.5 * (out + inside)
        if _distance(shape, ax + mid * ux, ay + mid * uy, az + mid * uz) > level:
            out = mid
        else:
            inside = mid
    return inside


@jit
def segment_surface(shape, ax, ay, az, ux, uy, uz):  # pragma: no cover - compiled
    """The segment ``a + t u`` (body axes), t in [0, 1], nearest the surface of ``shape``.

    Returns:
        ``(t, distance, px, py, pz, nx, ny, nz)``: the parameter of the
        nearest point, its signed distance to the surface [m], the surface
        point nearest it and the outward normal there (body axes).
    """
    uu = ux * ux + uy * uy + uz * uz
    if uu <= 1e-30:
        t = 0.0
    elif shape[0] == SPHERE:  # the point of the segment nearest the centre
        t = min(max(-(ax * ux + ay * uy + az * uz) / uu, 0.0), 1.0)
    else:  # golden section on the convex f(t) = d(a + t u)
        lo, hi = 0.0, 1.0
        t1 = hi - _INV_PHI * (hi - lo)
        t2 = lo + _INV_PHI * (hi - lo)
        f1 = _distance(shape, ax + t1 * ux, ay + t1 * uy, az + t1 * uz)
        f2 = _distance(shape, ax + t2 * ux, ay + t2 * uy, az + t2 * uz)
        for _ in range(GOLDEN_ITERATIONS):
            if f1 <= f2:
                hi, t2, f2 = t2, t1, f1
                t1 = hi - _INV_PHI * (hi - lo)
                f1 = _distance(shape, ax + t1 * ux, ay + t1 * uy, az + t1 * uz)
            else:
                lo, t1, f1 = t1, t2, f2
                t2 = lo + _INV_PHI * (hi - lo)
                f2 = _distance(shape, ax + t2 * ux, ay + t2 * uy, az + t2 * uz)
        t = 0.5 * (lo + hi)
        # the middle of the flat set {f <= f(t) + FLAT_TOLERANCE} (an interval: f is
        # convex): a capsule along a face is pushed at the middle of the line it touches
        level = _distance(shape, ax + t * ux, ay + t * uy, az + t * uz) + FLAT_TOLERANCE
        left = _flat_edge(shape, ax, ay, az, ux, uy, uz, 0.0, t, level)
        right = _flat_edge(shape, ax, ay, az, ux, uy, uz, 1.0, t, level)
        t = 0.5 * (left + right)
    dist, px, py, pz, nx, ny, nz = _surface(shape, ax + t * ux, ay + t * uy, az + t * uz)
    return t, dist, px, py, pz, nx, ny, nz


@jit
def capsule_contacts(
    shape, position, rotation, starts, ends, radius, depth, points, normals, centers
):  # pragma: no cover - compiled
    """Capsules (world segments ``starts``–``ends``, radii) against the object at a pose.

    The geometry of :func:`link_contacts` alone (for tests and the start
    check): per capsule the penetration, the object's surface point, the
    outward normal and the segment's point nearest the surface.

    Args:
        shape: Packed object shape (:func:`~multifinger.objects.kernels.shape_parameters`).
        position: Object COM (3,) [m].
        rotation: Body to world (3, 3).
        starts: Segment starts (M, 3) [m].
        ends: Segment ends (M, 3) [m].
        radius: Capsule radii (M,) [m].
        depth: Output penetrations (M,) [m] (> 0: touching).
        points: Output surface points (M, 3) [m].
        normals: Output outward normals (M, 3).
        centers: Output nearest segment points (M, 3) [m].
    """
    r = rotation
    for i in range(starts.shape[0]):
        wx = starts[i, 0] - position[0]
        wy = starts[i, 1] - position[1]
        wz = starts[i, 2] - position[2]
        ex, ey, ez = ends[i, 0] - starts[i, 0], ends[i, 1] - starts[i, 1], ends[i, 2] - starts[i, 2]
        ax = wx * r[0, 0] + wy * r[1, 0] + wz * r[2, 0]
        ay = wx * r[0, 1] + wy * r[1, 1] + wz * r[2, 1]
        az = wx * r[0, 2] + wy * r[1, 2] + wz * r[2, 2]
        ux = ex * r[0, 0] + ey * r[1, 0] + ez * r[2, 0]
        uy = ex * r[0, 1] + ey * r[1, 1] + ez * r[2, 1]
        uz = ex * r[0, 2] + ey * r[1, 2] + ez * r[2, 2]
        t, dist, px, py, pz, nx, ny, nz = segment_surface(shape, ax, ay, az, ux, uy, uz)
        depth[i] = radius[i] - dist
        for a in range(3):
            points[i, a] = r[a, 0] * px + r[a, 1] * py + r[a, 2] * pz + position[a]
            normals[i, a] = r[a, 0] * nx + r[a, 1] * ny + r[a, 2] * nz
        centers[i, 0] = starts[i, 0] + t * ex
        centers[i, 1] = starts[i, 1] + t * ey
        centers[i, 2] = starts[i, 2] + t * ez


@jit
def link_contacts(
    shape,
    bound,
    law,
    row,
    placements,
    jac,
    v,
    links,
    support,
    slip,
    h,
    depth,
    points,
    normals,
    sliding,
    near,
    force,
    stiffness,
    damping,
    link_jac,
):  # pragma: no cover - compiled
    r"""Every capsule's contact with the object at the current state, in one call.

    Args:
        shape: Packed object shape.
        bound: The object's bounding radius about its COM [m] (broad phase).
        law: Packed law (7,) (the fingertips').
        row: The world row (object pose and twist first).
        placements: Every joint's world placement (njoints, 12): the rotation
            column-major (9), then the translation (3) (Pinocchio's
            ``data.oMi`` as laid out in memory).
        jac: The world-frame joint Jacobian (6, nv) (``data.J``: linear at
            the world origin, then angular) after ``computeJointJacobians``.
        v: Joint velocities (nv,) [rad/s].
        links: Packed capsules (L, :data:`LINK_WIDTH`).
        support: (L, nv): 1 for the joints that move each capsule's link, 0 else.
        slip: Link friction springs (L, 3) [m], updated (0 when apart).
        h: Plant step [s].
        depth: Output penetrations (L,) [m] (-inf when the broad phase
            rules the capsule out; a negative bound when the distance at
            the segment's middle does).
        points: Output contact points on the object's surface (L, 3) [m].
        normals: Output outward normals there (L, 3).
        sliding: Output 1.0 where sliding, else 0.0 (L,).
        near: Output 1.0 where touching (the implicit step then includes the
            contact), else 0.0 (L,).
        force: Output: each link's force on the object (L, 3) [N].
        stiffness: Output :math:`\partial F/\partial x` (L, 3, 3) [N/m].
        damping: Output :math:`\partial F/\partial \dot x` (L, 3, 3) [N s/m].
        link_jac: Output: the Jacobian of the link's material point at the
            contact point (L, 3, nv) [m/rad] (touching capsules only).
    """
    nv = v.shape[0]
    position, rot = row[0:3], row[3:12].reshape(3, 3)
    vel, omega = row[12:15], row[15:18]
    k, d_n, kt, d_t, p, hunt = law[0], law[1], law[3], law[4], law[5], law[6] != 0.0
    rel = np.empty(3)
    out = np.empty(3)
    n = np.empty(3)
    for i in range(links.shape[0]):
        j = int(links[i, 0])
        m = placements[j]
        # world segment: a = R a_j + t, e = R (b_j - a_j)
        lax, lay, laz = links[i, 1], links[i, 2], links[i, 3]
        lux, luy, luz = links[i, 4] - lax, links[i, 5] - lay, links[i, 6] - laz
        wax = m[0] * lax + m[3] * lay + m[6] * laz + m[9]
        way = m[1] * lax + m[4] * lay + m[7] * laz + m[10]
        waz = m[2] * lax + m[5] * lay + m[8] * laz + m[11]
        wux = m[0] * lux + m[3] * luy + m[6] * luz
        wuy = m[1] * lux + m[4] * luy + m[7] * luz
        wuz = m[2] * lux + m[5] * luy + m[8] * luz
        radius, half = links[i, 7], links[i, 8]
        cx = wax + 0.5 * wux - position[0]
        cy = way + 0.5 * wuy - position[1]
        cz = waz + 0.5 * wuz - position[2]
        reach = bound + half + radius
        touching = False
        if cx * cx + cy * cy + cz * cz <= reach * reach:
            # the body frame: R^T (a - p), R^T e
            wx, wy, wz = wax - position[0], way - position[1], waz - position[2]
            bx = wx * rot[0, 0] + wy * rot[1, 0] + wz * rot[2, 0]
            by = wx * rot[0, 1] + wy * rot[1, 1] + wz * rot[2, 1]
            bz = wx * rot[0, 2] + wy * rot[1, 2] + wz * rot[2, 2]
            ux = wux * rot[0, 0] + wuy * rot[1, 0] + wuz * rot[2, 0]
            uy = wux * rot[0, 1] + wuy * rot[1, 1] + wuz * rot[2, 1]
            uz = wux * rot[0, 2] + wuy * rot[1, 2] + wuz * rot[2, 2]
            # the distance is 1-Lipschitz: apart by more than half + r at the middle, apart
            middle = _distance(shape, bx + 0.5 * ux, by + 0.5 * uy, bz + 0.5 * uz)
            if middle > half + radius:
                depth[i] = radius + half - middle  # < 0: a bound, not the depth
            else:
                _, dist, px, py, pz, nx, ny, nz = segment_surface(shape, bx, by, bz, ux, uy, uz)
                depth[i] = radius - dist
                for a in range(3):
                    points[i, a] = rot[a, 0] * px + rot[a, 1] * py + rot[a, 2] * pz + position[a]
                    normals[i, a] = rot[a, 0] * nx + rot[a, 1] * ny + rot[a, 2] * nz
                touching = depth[i] > 0.0
        else:
            depth[i] = -math.inf
        if not touching:
            for a in range(3):
                slip[i, a] = 0.0
                force[i, a] = 0.0
                for b in range(3):
                    stiffness[i, a, b] = 0.0
                    damping[i, a, b] = 0.0
            sliding[i] = 0.0
            near[i] = 0.0
            continue
        near[i] = 1.0
        c0, c1, c2 = points[i, 0], points[i, 1], points[i, 2]
        # J_c = J_lin - [c]x J_ang on the joints that move the link
        jc = link_jac[i]
        for col in range(nv):
            s = support[i, col]
            if s == 0.0:
                jc[0, col] = 0.0
                jc[1, col] = 0.0
                jc[2, col] = 0.0
                continue
            w0, w1, w2 = jac[3, col], jac[4, col], jac[5, col]
            jc[0, col] = jac[0, col] + (w1 * c2 - w2 * c1)
            jc[1, col] = jac[1, col] + (w2 * c0 - w0 * c2)
            jc[2, col] = jac[2, col] + (w0 * c1 - w1 * c0)
        lx, ly, lz = c0 - position[0], c1 - position[1], c2 - position[2]
        for a in range(3):
            s = 0.0
            for col in range(nv):
                s += jc[a, col] * v[col]
            rel[a] = s
        rel[0] -= vel[0] + (omega[1] * lz - omega[2] * ly)
        rel[1] -= vel[1] + (omega[2] * lx - omega[0] * lz)
        rel[2] -= vel[2] + (omega[0] * ly - omega[1] * lx)
        for a in range(3):
            n[a] = normals[i, a]
        slides = coulomb_point(law, depth[i], n, rel, slip, i, h, out)
        sliding[i] = 1.0 if slides else 0.0
        for a in range(3):
            force[i, a] = -out[a]
        dd = depth[i]
        if hunt:
            kn = p * k * dd ** (p - 1.0)
            dn = d_n * dd**p
        else:
            kn, dn = k, d_n
        ks, ds = (0.0, 0.0) if slides else (kt, d_t)
        for a in range(3):
            for b in range(3):
                nn = n[a] * n[b]
                tangent = (1.0 if a == b else 0.0) - nn
                stiffness[i, a, b] = kn * nn + ks * tangent
                damping[i, a, b] = dn * nn + ds * tangent


__all__ = [
    "FLAT_ITERATIONS",
    "FLAT_TOLERANCE",
    "GOLDEN_ITERATIONS",
    "LINK_WIDTH",
    "capsule_contacts",
    "link_contacts",
    "segment_surface",
]
