r"""Compiled kernels of the free-object world: contact geometry, the stick-slip law, integration.

The closed loop with a free object runs, per plant step, the fingertip
contacts (sphere against the object's shape, the friction law, the
derivatives the implicit hand step needs) and the object's step (ground
contacts, the wrench, the momentum-conserving integration). As numpy
expressions that was some hundred small array operations per step, each with
a fixed cost of ~0.5 µs; here each is one compiled call over buffers bound
once (:class:`~multifinger.simulation.object_world.ObjectWorld`,
:class:`~multifinger.objects.ObjectScene`).

The numpy implementations stay as the readable reference and the public
per-call API: :meth:`RigidObject.sphere_contact` (with each shape's
``_closest_surface``), :meth:`RigidObject.plane_contact`,
:meth:`CoulombContact.forces <multifinger.contact.CoulombContact.forces>`.
``tests/test_object_kernels.py`` holds every kernel to them (and the
exponential map to ``pin.exp3``) to 1e-12 over seeded random geometries. The
kernels do the same arithmetic point by point, so they agree to rounding, not
bit for bit (a sum of three products may associate differently).

Packed parameters (built by :func:`shape_parameters`, :func:`law_parameters`):

* shape: ``(kind, a, b, c)`` with kind :data:`SPHERE` (a = radius),
  :data:`BOX` (a, b, c = half edges), :data:`CYLINDER` (a = radius,
  b = half length) or :data:`CAPSULE` (a = radius, b = half the segment);
  :data:`MESH` (a convex hull of F triangles): ``(MESH, F, 0, 0)``, then
  the face planes, 4 floats each (outward unit normal :math:`n`, offset
  :math:`d = n \cdot a`), then the triangles, 9 floats each (corners a, b, c);
* law: ``(k, d, mu, k_t, d_t, p, hunt)`` (hunt = 1 for Hunt-Crossley);
* patch: ``(mu_t, k_theta, d_theta, on)`` of a soft fingertip's torsional
  friction (:class:`~multifinger.objects.torsional_patch.TorsionalPatch`;
  all 0 for point contacts);
* a scene's state: one row of :data:`STATE_WIDTH` per object, position (3),
  rotation (9, row-major), velocity (3), angular velocity (3), angular
  momentum (3): the first 18 are the world's object row.
"""

from __future__ import annotations

import math

import numpy as np

from multifinger.jit import jit, jit_inline

#: Shape codes of the packed shape parameters.
SPHERE, BOX, CYLINDER, CAPSULE, MESH = 0, 1, 2, 3, 4

#: Floats per object in a scene's packed state (see the module docstring).
STATE_WIDTH = 21
#: Floats per object in a scene's packed body constants: 1/m, I^-1 in body
#: axes (9, row-major), weight m g (3), plane offset of its ground points.
BODY_WIDTH = 14
#: Floats per ground point in a scene's contact buffer: depth, point (3),
#: force (3), sliding (1 or 0).
GROUND_WIDTH = 8
#: Below this rotation angle [rad] the exponential map uses its Taylor series.
_EXP_TAYLOR = 1e-4


def shape_parameters(obj: object) -> np.ndarray:
    """The packed shape of an object (see the module docstring): (4,), or (4 + 13 F,) a mesh."""
    kind = obj.kind  # type: ignore[attr-defined]
    if kind == "sphere":
        return np.array([SPHERE, obj.radius, 0.0, 0.0])  # type: ignore[attr-defined]
    if kind == "box":
        return np.array([BOX, *(0.5 * np.asarray(obj.size))])  # type: ignore[attr-defined]
    if kind == "cylinder":
        return np.array([CYLINDER, obj.radius, 0.5 * obj.length, 0.0])  # type: ignore[attr-defined]
    if kind == "capsule":
        return np.array([CAPSULE, obj.radius, 0.5 * obj.length, 0.0])  # type: ignore[attr-defined]
    if kind == "mesh":
        normals, offsets = obj.face_planes  # type: ignore[attr-defined]
        triangles = obj.hull_vertices[obj.hull_faces]  # type: ignore[attr-defined]
        planes = np.column_stack([normals, offsets]).ravel()
        return np.concatenate([[MESH, len(offsets), 0.0, 0.0], planes, triangles.ravel()])
    raise ValueError(f"no packed shape for a {kind!r}")  # pragma: no cover


def law_parameters(law: object) -> np.ndarray:
    """The packed ``(k, d, mu, k_t, d_t, p, hunt)`` of a :class:`CoulombContact` (7,)."""
    return np.array(
        [
            law.stiffness,  # type: ignore[attr-defined]
            law.damping,  # type: ignore[attr-defined]
            law.friction,  # type: ignore[attr-defined]
            law.tangential_stiffness,  # type: ignore[attr-defined]
            law.tangential_damping,  # type: ignore[attr-defined]
            law.exponent,  # type: ignore[attr-defined]
            1.0 if law.law == "hunt_crossley" else 0.0,  # type: ignore[attr-defined]
        ]
    )


# ---------------------------------------------------------------- geometry
@jit
def closest_surface(shape, x, y, z):  # pragma: no cover - compiled
    """Signed distance, surface point and outward normal of one body-frame point.

    The per-point form of each shape's ``_closest_surface`` (same branches,
    same tie rules).

    Returns:
        ``(distance, px, py, pz, nx, ny, nz)`` in body axes.
    """
    kind = shape[0]
    if kind == SPHERE:
        radius = shape[1]
        dist = math.sqrt(x * x + y * y + z * z)
        if dist > 1e-15:
            nx, ny, nz = x / dist, y / dist, z / dist
        else:
            nx, ny, nz = 0.0, 0.0, 1.0
        return dist - radius, radius * nx, radius * ny, radius * nz, nx, ny, nz
    if kind == BOX:
        hx, hy, hz = shape[1], shape[2], shape[3]
        cx = min(max(x, -hx), hx)
        cy = min(max(y, -hy), hy)
        cz = min(max(z, -hz), hz)
        dx, dy, dz = x - cx, y - cy, z - cz
        qx, qy, qz = abs(x) - hx, abs(y) - hy, abs(z) - hz
        # np.argmax: the first of equal maxima
        face, q, c, h = 0, qx, x, hx
        if qy > q:
            face, q, c, h = 1, qy, y, hy
        if qz > q:
            face, q, c, h = 2, qz, z, hz
        if q > 0.0:  # outside: the nearest point of the solid
            dist = math.sqrt(dx * dx + dy * dy + dz * dz)
            return dist, cx, cy, cz, dx / dist, dy / dist, dz / dist
        sign = -1.0 if c < 0.0 else 1.0
        px, py, pz = x, y, z
        nx, ny, nz = 0.0, 0.0, 0.0
        if face == 0:
            px, nx = sign * h, sign
        elif face == 1:
            py, ny = sign * h, sign
        else:
            pz, nz = sign * h, sign
        return q, px, py, pz, nx, ny, nz
    if kind == CAPSULE:
        radius, half = shape[1], shape[2]
        sz = min(max(z, -half), half)
        dz = z - sz
        dist = math.sqrt(x * x + y * y + dz * dz)
        if dist > 1e-15:
            nx, ny, nz = x / dist, y / dist, dz / dist
        else:
            nx, ny, nz = 1.0, 0.0, 0.0
        return dist - radius, radius * nx, radius * ny, sz + radius * nz, nx, ny, nz
    if kind == MESH:
        return _closest_on_hull(shape, x, y, z)
    # cylinder along body z
    radius, half = shape[1], shape[2]
    rho = math.hypot(x, y)
    if rho <= 1e-15:
        ex, ey = 1.0, 0.0
    else:
        ex, ey = x / rho, y / rho
    zsign = -1.0 if z < 0.0 else 1.0
    d_side = rho - radius
    d_cap = abs(z) - half
    if d_side > 0.0 or d_cap > 0.0:
        rho_c = min(rho, radius)
        cx, cy, cz = rho_c * ex, rho_c * ey, min(max(z, -half), half)
        dx, dy, dz = x - cx, y - cy, z - cz
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        return dist, cx, cy, cz, dx / dist, dy / dist, dz / dist
    if d_side >= d_cap:
        return max(d_side, d_cap), radius * ex, radius * ey, z, ex, ey, 0.0
    return max(d_side, d_cap), x, y, zsign * half, 0.0, 0.0, zsign


@jit
def _closest_on_hull(shape, x, y, z):  # pragma: no cover - compiled
    """:func:`closest_surface` of a packed convex mesh (the face planes, then the triangles)."""
    nf = int(shape[1])
    best, best_face = -math.inf, 0
    for f in range(nf):  # the highest face plane: np.argmax's first of equal maxima
        o = 4 + 4 * f
        s = shape[o] * x + shape[o + 1] * y + shape[o + 2] * z - shape[o + 3]
        if s > best:
            best, best_face = s, f
    o = 4 + 4 * best_face
    fx, fy, fz = shape[o], shape[o + 1], shape[o + 2]
    if best <= 0.0:  # inside: the projection on the nearest face plane
        return best, x - best * fx, y - best * fy, z - best * fz, fx, fy, fz
    d2_best, cx, cy, cz = math.inf, 0.0, 0.0, 0.0
    corners = 4 + 4 * nf
    for f in range(nf):  # outside: the nearest point of the faces seen from x
        o = 4 + 4 * f
        if shape[o] * x + shape[o + 1] * y + shape[o + 2] * z - shape[o + 3] <= 0.0:
            continue
        px, py, pz = _closest_on_triangle(shape, corners + 9 * f, x, y, z)
        d2 = (x - px) ** 2 + (y - py) ** 2 + (z - pz) ** 2
        if d2 < d2_best:
            d2_best, cx, cy, cz = d2, px, py, pz
    dist = math.sqrt(d2_best)
    if dist > 1e-15:
        return dist, cx, cy, cz, (x - cx) / dist, (y - cy) / dist, (z - cz) / dist
    return dist, cx, cy, cz, fx, fy, fz


@jit
def _closest_on_triangle(t, o, x, y, z):  # pragma: no cover - compiled
    """Nearest point of the triangle ``t[o:o+9]`` (corners a, b, c) to x (Ericson, 5.1.5)."""
    ax, ay, az = t[o], t[o + 1], t[o + 2]
    abx, aby, abz = t[o + 3] - ax, t[o + 4] - ay, t[o + 5] - az
    acx, acy, acz = t[o + 6] - ax, t[o + 7] - ay, t[o + 8] - az
    apx, apy, apz = x - ax, y - ay, z - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az  # vertex a
    bpx, bpy, bpz = x - t[o + 3], y - t[o + 4], z - t[o + 5]
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return t[o + 3], t[o + 4], t[o + 5]  # vertex b
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        s = d1 / (d1 - d3)
        return ax + s * abx, ay + s * aby, az + s * abz  # edge ab
    cpx, cpy, cpz = x - t[o + 6], y - t[o + 7], z - t[o + 8]
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return t[o + 6], t[o + 7], t[o + 8]  # vertex c
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        s = d2 / (d2 - d6)
        return ax + s * acx, ay + s * acy, az + s * acz  # edge ac
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        s = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        bx, by, bz = t[o + 3], t[o + 4], t[o + 5]
        return bx + s * (t[o + 6] - bx), by + s * (t[o + 7] - by), bz + s * (t[o + 8] - bz)
    denom = 1.0 / (va + vb + vc)  # inside the face: barycentric (u, v, w)
    v = vb * denom
    w = vc * denom
    return ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w


@jit
def sphere_contacts(
    shape, position, rotation, centers, radius, depth, points, normals
):  # pragma: no cover - compiled
    """:meth:`RigidObject.sphere_contact` of M spheres, into ``depth``, ``points``, ``normals``.

    Args:
        shape: Packed shape (4,), (4 + 13 F,) for a mesh.
        position: COM (3,) [m].
        rotation: Body to world (3, 3).
        centers: Sphere centres (M, 3) [m].
        radius: Radii (M,) [m].
        depth: Output (M,) [m].
        points: Output surface points (M, 3) [m].
        normals: Output outward normals (M, 3).
    """
    for i in range(centers.shape[0]):
        _sphere_contact(shape, position, rotation, centers, radius, i, depth, points, normals)


@jit_inline
def _sphere_contact(
    shape, position, r, centers, radius, i, depth, points, normals
):  # pragma: no cover - compiled
    wx = centers[i, 0] - position[0]
    wy = centers[i, 1] - position[1]
    wz = centers[i, 2] - position[2]
    bx = wx * r[0, 0] + wy * r[1, 0] + wz * r[2, 0]  # R^T (c - p)
    by = wx * r[0, 1] + wy * r[1, 1] + wz * r[2, 1]
    bz = wx * r[0, 2] + wy * r[1, 2] + wz * r[2, 2]
    dist, px, py, pz, nx, ny, nz = closest_surface(shape, bx, by, bz)
    depth[i] = radius[i] - dist
    for a in range(3):
        points[i, a] = r[a, 0] * px + r[a, 1] * py + r[a, 2] * pz + position[a]
        normals[i, a] = r[a, 0] * nx + r[a, 1] * ny + r[a, 2] * nz


# ---------------------------------------------------------------- the stick-slip law
@jit
def _spring_trial(law, depth, n, rel, u, j, h):  # pragma: no cover - compiled
    """A touching point's normal force and its tangential spring's trial step.

    Returns:
        ``(lam, u0, u1, u2, f0, f1, f2)``: the normal force [N] (>= 0), the
        slip spring row ``j`` stepped by the tangential velocity over ``h``
        (projected off the normal) [m] and its trial tangential force [N].
    """
    k, d, kt, d_t, p = law[0], law[1], law[3], law[4], law[5]
    vn = rel[0] * n[0] + rel[1] * n[1] + rel[2] * n[2]
    if law[6] == 0.0:
        lam = depth * k - vn * d
    else:
        lam = depth**p * (k - d * vn)
    lam = max(lam, 0.0)
    un = u[j, 0] * n[0] + u[j, 1] * n[1] + u[j, 2] * n[2]
    t0 = rel[0] - vn * n[0]
    t1 = rel[1] - vn * n[1]
    t2 = rel[2] - vn * n[2]
    u0 = u[j, 0] - un * n[0] + t0 * h
    u1 = u[j, 1] - un * n[1] + t1 * h
    u2 = u[j, 2] - un * n[2] + t2 * h
    f0 = u0 * -kt - t0 * d_t
    f1 = u1 * -kt - t1 * d_t
    f2 = u2 * -kt - t2 * d_t
    return lam, u0, u1, u2, f0, f1, f2


@jit
def coulomb_point(law, depth, n, rel, u, j, h, out):  # pragma: no cover - compiled
    """:meth:`CoulombContact.forces` at one point: the force on B into ``out`` (3,).

    Args:
        law: Packed law (7,).
        depth: Penetration [m].
        n: Unit normal from A to B (3,).
        rel: :math:`v_B - v_A` (3,) [m/s].
        u: Slip springs (M, 3) [m]; row ``j`` is read and overwritten.
        j: The row of ``u``.
        h: Step [s].
        out: Force on B (3,) [N].

    Returns:
        Whether the point slides (always False when not touching).
    """
    mu, kt = law[2], law[3]
    if not depth > 0.0:
        for a in range(3):
            u[j, a] = 0.0
            out[a] = 0.0
        return False
    lam, u0, u1, u2, f0, f1, f2 = _spring_trial(law, depth, n, rel, u, j, h)
    magnitude2 = f0 * f0 + f1 * f1 + f2 * f2
    limit = lam * mu
    sliding = magnitude2 > limit * limit
    if sliding:
        scale = limit / math.sqrt(magnitude2)
        f0, f1, f2 = f0 * scale, f1 * scale, f2 * scale
        inv = -1.0 / kt
        u0, u1, u2 = f0 * inv, f1 * inv, f2 * inv
    u[j, 0], u[j, 1], u[j, 2] = u0, u1, u2
    out[0] = f0 + lam * n[0]
    out[1] = f1 + lam * n[1]
    out[2] = f2 + lam * n[2]
    return sliding


@jit
def coulomb_forces(
    law, depth, normal, rel_velocity, slip, h, force, sliding
):  # pragma: no cover - compiled
    """:meth:`CoulombContact.forces` of M points into ``force`` (M, 3) and ``sliding`` (M,)."""
    out = np.empty(3)
    for i in range(depth.shape[0]):
        sliding[i] = coulomb_point(law, depth[i], normal[i], rel_velocity[i], slip, i, h, out)
        force[i, 0], force[i, 1], force[i, 2] = out[0], out[1], out[2]


@jit
def soft_point(law, patch, depth, n, rel, spin, u, theta, j, h, out):  # pragma: no cover - compiled
    r""":func:`coulomb_point` with torsional friction over a patch (a soft finger).

    Args:
        law: Packed law (7,).
        patch: Packed patch ``(mu_t, k_theta, d_theta, on)`` (4,).
        depth: Penetration [m].
        n: Unit normal from A to B (3,).
        rel: :math:`v_B - v_A` (3,) [m/s].
        spin: :math:`(\omega_B - \omega_A) \cdot n` [rad/s].
        u: Slip springs (M, 3) [m]; row ``j`` is read and overwritten.
        theta: Torsion springs (M,) [rad]; entry ``j`` is read and overwritten.
        j: The row.
        h: Step [s].
        out: Force on B (3,) [N].

    Returns:
        ``(sliding, moment)``: whether the point slides (in translation or
        torsion: the trial left the ellipsoidal limit surface) and the moment
        on B about ``n`` [N m].
    """
    mu, kt = law[2], law[3]
    mu_t, k_th, d_th = patch[0], patch[1], patch[2]
    if not depth > 0.0:
        for a in range(3):
            u[j, a] = 0.0
            out[a] = 0.0
        theta[j] = 0.0
        return False, 0.0
    lam, u0, u1, u2, f0, f1, f2 = _spring_trial(law, depth, n, rel, u, j, h)
    th = theta[j] + spin * h
    moment = th * -k_th - spin * d_th
    limit, twist_limit = lam * mu, lam * mu_t
    magnitude2 = f0 * f0 + f1 * f1 + f2 * f2
    # (|f| / limit)^2 + (m / twist_limit)^2 with x / 0 = 0 for x = 0, else inf
    ratio2 = 0.0
    if magnitude2 > 0.0:
        ratio2 += magnitude2 / (limit * limit) if limit > 0.0 else math.inf
    if moment != 0.0:
        ratio2 += moment * moment / (twist_limit * twist_limit) if twist_limit > 0.0 else math.inf
    sliding = ratio2 > 1.0
    if sliding:
        scale = 1.0 / math.sqrt(ratio2)  # 0 when a limit is 0 with a nonzero trial
        f0, f1, f2, moment = f0 * scale, f1 * scale, f2 * scale, moment * scale
        inv = -1.0 / kt
        u0, u1, u2 = f0 * inv, f1 * inv, f2 * inv
        th = -moment / k_th
    u[j, 0], u[j, 1], u[j, 2] = u0, u1, u2
    theta[j] = th
    out[0] = f0 + lam * n[0]
    out[1] = f1 + lam * n[1]
    out[2] = f2 + lam * n[2]
    return sliding, moment


# ---------------------------------------------------------------- the fingertip contacts
@jit
def tip_contacts(
    shape,
    law,
    patch,
    row,
    tips,
    tip_vel,
    radius,
    slip,
    torsion,
    moment,
    h,
    force,
    stiffness,
    damping,
):  # pragma: no cover - compiled
    r"""The world's fingertip contacts (``ObjectWorld.contact_kernel``), in one call.

    Args:
        shape: Packed object shape (4,), (4 + 13 F,) for a mesh.
        law: Packed fingertip law (7,).
        patch: Packed torsional patch (4,); ``patch[3] == 0``: point contacts
            (the moments stay 0).
        row: The world row: object (18), then the contact block of N
            fingertips (points, normals, depth, sliding, slip velocity),
            filled here.
        tips: Fingertip centres (N, 3) [m].
        tip_vel: Their velocities (N, 3) [m/s].
        radius: Fingertip radii (N,) [m].
        slip: Fingertip friction springs (N, 3) [m], updated.
        torsion: Fingertip torsion springs (N,) [rad], updated (soft fingers).
        moment: Output: each fingertip's moment on the object about its
            outward normal (N,) [N m] (soft fingers; the fingertip does not
            spin, so the relative spin is :math:`-\omega \cdot n`).
        h: Plant step [s].
        force: Output: each fingertip's force on the object (N, 3) [N].
        stiffness: Output :math:`\partial F/\partial x` (N, 3, 3) [N/m]:
            :math:`k_n nn^T + k_t s (I - nn^T)`, s = 1 when sticking.
        damping: Output :math:`\partial F/\partial \dot x` (N, 3, 3) [N s/m].
    """
    nf = tips.shape[0]
    position, rotation = row[0:3], row[3:12].reshape(3, 3)
    vel, omega = row[12:15], row[15:18]
    block = row[18:]
    points = block[: 3 * nf].reshape(nf, 3)
    normals = block[3 * nf : 6 * nf].reshape(nf, 3)
    depth = block[6 * nf : 7 * nf]
    sliding = block[7 * nf : 8 * nf]
    slip_velocity = block[8 * nf : 11 * nf].reshape(nf, 3)
    k, d_n, kt, d_t, p, hunt = law[0], law[1], law[3], law[4], law[5], law[6] != 0.0
    soft = patch[3] != 0.0
    rel = np.empty(3)
    out = np.empty(3)
    for i in range(nf):
        _sphere_contact(shape, position, rotation, tips, radius, i, depth, points, normals)
        n = normals[i]
        lx = points[i, 0] - position[0]
        ly = points[i, 1] - position[1]
        lz = points[i, 2] - position[2]
        rel[0] = tip_vel[i, 0] - vel[0] - (omega[1] * lz - omega[2] * ly)
        rel[1] = tip_vel[i, 1] - vel[1] - (omega[2] * lx - omega[0] * lz)
        rel[2] = tip_vel[i, 2] - vel[2] - (omega[0] * ly - omega[1] * lx)
        vn = rel[0] * n[0] + rel[1] * n[1] + rel[2] * n[2]
        for a in range(3):
            slip_velocity[i, a] = rel[a] - vn * n[a]
        if soft:
            spin = -(omega[0] * n[0] + omega[1] * n[1] + omega[2] * n[2])
            slides, on_tip = soft_point(
                law, patch, depth[i], n, rel, spin, slip, torsion, i, h, out
            )
            moment[i] = -on_tip
        else:
            slides = coulomb_point(law, depth[i], n, rel, slip, i, h, out)
        sliding[i] = 1.0 if slides else 0.0
        for a in range(3):
            force[i, a] = -out[a]
        # d(force on the object)/d(tip position, velocity), for the implicit hand step
        dd = depth[i]
        if dd > 0.0:
            if hunt:
                kn = p * k * dd ** (p - 1.0)
                dn = d_n * dd**p
            else:
                kn, dn = k, d_n
            ks, ds = (0.0, 0.0) if slides else (kt, d_t)
        else:
            kn, dn, ks, ds = 0.0, 0.0, 0.0, 0.0
        for a in range(3):
            for b in range(3):
                nn = n[a] * n[b]
                tangent = (1.0 if a == b else 0.0) - nn
                stiffness[i, a, b] = kn * nn + ks * tangent
                damping[i, a, b] = dn * nn + ds * tangent


# ---------------------------------------------------------------- integration
@jit_inline
def exp3(wx, wy, wz, out):  # pragma: no cover - compiled
    r"""Rotation :math:`\exp([w]_\times)` into ``out`` (3, 3) (Rodrigues; ``pin.exp3``)."""
    t2 = wx * wx + wy * wy + wz * wz
    t = math.sqrt(t2)
    if t > _EXP_TAYLOR:
        ct, st = math.cos(t), math.sin(t)
        a = (1.0 - ct) / t2
        b = st / t
    else:
        ct = 1.0 - t2 / 2.0
        a = 0.5 - t2 / 24.0
        b = 1.0 - t2 / 6.0
    out[0, 0] = a * wx * wx + ct
    out[1, 1] = a * wy * wy + ct
    out[2, 2] = a * wz * wz + ct
    out[0, 1] = a * wx * wy - b * wz
    out[1, 0] = a * wx * wy + b * wz
    out[0, 2] = a * wx * wz + b * wy
    out[2, 0] = a * wx * wz - b * wy
    out[1, 2] = a * wy * wz - b * wx
    out[2, 1] = a * wy * wz + b * wx


@jit_inline
def _matmul3(a, b, out):  # pragma: no cover - compiled
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]


@jit_inline
def _omega(rotation, inverse, momentum, out):  # pragma: no cover - compiled
    r""":math:`R I^{-1} R^T L` into ``out`` (3,)."""
    s0 = rotation[0, 0] * momentum[0] + rotation[1, 0] * momentum[1] + rotation[2, 0] * momentum[2]
    s1 = rotation[0, 1] * momentum[0] + rotation[1, 1] * momentum[1] + rotation[2, 1] * momentum[2]
    s2 = rotation[0, 2] * momentum[0] + rotation[1, 2] * momentum[1] + rotation[2, 2] * momentum[2]
    b0 = inverse[0, 0] * s0 + inverse[0, 1] * s1 + inverse[0, 2] * s2
    b1 = inverse[1, 0] * s0 + inverse[1, 1] * s1 + inverse[1, 2] * s2
    b2 = inverse[2, 0] * s0 + inverse[2, 1] * s1 + inverse[2, 2] * s2
    for a in range(3):
        out[a] = rotation[a, 0] * b0 + rotation[a, 1] * b1 + rotation[a, 2] * b2


@jit
def integrate_body(
    p, rotation, v, omega, momentum, inverse_mass, inverse, force, torque, h, tmp
):  # pragma: no cover - compiled
    """One step of :func:`~multifinger.objects.free_body.integrate_free_bodies` for one body.

    ``tmp`` is scratch (3, 3, 3).
    """
    scale = inverse_mass * h
    for a in range(3):
        v[a] += force[a] * scale
        momentum[a] += torque[a] * h
    half = 0.5 * h
    turn, mid, w = tmp[0], tmp[1], tmp[2, 0]
    # midpoint rotation, predicted with the angular velocity at the start of the step
    exp3(omega[0] * half, omega[1] * half, omega[2] * half, turn)
    _matmul3(turn, rotation, mid)
    _omega(mid, inverse, momentum, w)
    exp3(w[0] * h, w[1] * h, w[2] * h, turn)
    _matmul3(turn, rotation, mid)
    for i in range(3):
        for j in range(3):
            rotation[i, j] = mid[i, j]
    _omega(rotation, inverse, momentum, omega)
    for a in range(3):
        p[a] += v[a] * h


@jit
def integrate_bodies(state, body, wrench, h):  # pragma: no cover - compiled
    """Integrate every body of a packed state under a world wrench (n, 6), gravity excluded."""
    tmp = np.empty((3, 3, 3))
    for i in range(state.shape[0]):
        s = state[i]
        integrate_body(
            s[0:3],
            s[3:12].reshape(3, 3),
            s[12:15],
            s[15:18],
            s[18:21],
            body[i, 0],
            body[i, 1:10].reshape(3, 3),
            wrench[i, 0:3],
            wrench[i, 3:6],
            h,
            tmp,
        )


@jit
def integrate_arrays(
    positions,
    rotations,
    velocities,
    momenta,
    omegas,
    inverse_mass,
    inverse_inertia,
    force,
    torque,
    h,
):  # pragma: no cover - compiled
    """:func:`~multifinger.objects.free_body.integrate_free_bodies` on separate arrays."""
    tmp = np.empty((3, 3, 3))
    for i in range(positions.shape[0]):
        integrate_body(
            positions[i],
            rotations[i],
            velocities[i],
            omegas[i],
            momenta[i],
            inverse_mass[i, 0],
            inverse_inertia[i],
            force[i],
            torque[i],
            h,
            tmp,
        )


# ---------------------------------------------------------------- the scene's step
@jit
def scene_step(
    state, body, wrench, ground_points, owner, plane, law, slip, contacts, h
):  # pragma: no cover - compiled
    r"""One :meth:`ObjectScene.step`: ground contacts, gravity, the wrench, integration.

    Args:
        state: Packed state (n, 21), advanced in place.
        body: Packed body constants (n, 14).
        wrench: External world force at the COM and torque about it (n, 6)
            [N, N m]; gravity and the ground are added here (it is
            overwritten with the total).
        ground_points: Every object's ground points in body axes (P, 3) [m].
        owner: Object of each ground point (P,).
        plane: ``(n_x, n_y, n_z, n·x_0)``: the ground's normal and height;
            ignored when P = 0.
        law: Packed object-ground law (7,).
        slip: Ground points' slip springs (P, 3) [m], updated.
        contacts: Output (P, 8): depth, point, force, sliding.
        h: Step [s].
    """
    for i in range(state.shape[0]):
        for a in range(3):
            wrench[i, a] += body[i, 10 + a]
    lever = np.empty(3)
    vel = np.empty(3)
    out = np.empty(3)
    normal = plane[0:3]
    for j in range(ground_points.shape[0]):
        i = owner[j]
        s = state[i]
        r = s[3:12].reshape(3, 3)
        offset = body[i, 13]
        for a in range(3):
            lever[a] = (
                ground_points[j, 0] * r[a, 0]
                + ground_points[j, 1] * r[a, 1]
                + ground_points[j, 2] * r[a, 2]
                - offset * normal[a]
            )
        wx, wy, wz = s[15], s[16], s[17]
        vel[0] = s[12] + (wy * lever[2] - wz * lever[1])
        vel[1] = s[13] + (wz * lever[0] - wx * lever[2])
        vel[2] = s[14] + (wx * lever[1] - wy * lever[0])
        px, py, pz = lever[0] + s[0], lever[1] + s[1], lever[2] + s[2]
        depth = plane[3] - (px * normal[0] + py * normal[1] + pz * normal[2])
        slides = coulomb_point(law, depth, normal, vel, slip, j, h, out)
        c = contacts[j]
        c[0], c[1], c[2], c[3] = depth, px, py, pz
        c[4], c[5], c[6] = out[0], out[1], out[2]
        c[7] = 1.0 if slides else 0.0
        wrench[i, 0] += out[0]
        wrench[i, 1] += out[1]
        wrench[i, 2] += out[2]
        wrench[i, 3] += lever[1] * out[2] - lever[2] * out[1]
        wrench[i, 4] += lever[2] * out[0] - lever[0] * out[2]
        wrench[i, 5] += lever[0] * out[1] - lever[1] * out[0]
    integrate_bodies(state, body, wrench, h)


@jit
def world_advance(
    tip_force,
    tip_moment,
    row,
    push,
    link_force,
    link_points,
    state,
    body,
    wrench,
    ground_points,
    owner,
    plane,
    law,
    slip,
    contacts,
    h,
):  # pragma: no cover - compiled
    """``ObjectWorld.advance_kernel``: the fingertips' and links' wrench (+ a push), the step.

    Args:
        tip_force: The fingertips' forces on the object (N, 3) [N], at the
            contact points of ``row``.
        tip_moment: Their moments about the outward normals of ``row`` (N,)
            [N m] (soft fingers; zeros for point contacts).
        row: The world row (its object part is refreshed from the new state).
        push: A disturbance's force and torque over the step (6,) [N, N m].
        link_force: The finger links' forces on the object (L, 3) [N] (0
            where not touching; L = 0 without link contacts).
        link_points: Their contact points (L, 3) [m].
        state: As :func:`scene_step` (one object).
        body: As :func:`scene_step`.
        wrench: Scratch (1, 6) (the total wrench on exit).
        ground_points: As :func:`scene_step`.
        owner: As :func:`scene_step`.
        plane: As :func:`scene_step`.
        law: As :func:`scene_step`.
        slip: As :func:`scene_step`.
        contacts: As :func:`scene_step`.
        h: Step [s].
    """
    nf = tip_force.shape[0]
    points = row[18 : 18 + 3 * nf].reshape(nf, 3)
    normals = row[18 + 3 * nf : 18 + 6 * nf].reshape(nf, 3)
    fx, fy, fz, tx, ty, tz = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    for i in range(nf):
        lx, ly, lz = points[i, 0] - row[0], points[i, 1] - row[1], points[i, 2] - row[2]
        f0, f1, f2 = tip_force[i, 0], tip_force[i, 1], tip_force[i, 2]
        fx += f0
        fy += f1
        fz += f2
        tx += ly * f2 - lz * f1
        ty += lz * f0 - lx * f2
        tz += lx * f1 - ly * f0
        m = tip_moment[i]
        if m != 0.0:
            tx += m * normals[i, 0]
            ty += m * normals[i, 1]
            tz += m * normals[i, 2]
    for i in range(link_force.shape[0]):
        f0, f1, f2 = link_force[i, 0], link_force[i, 1], link_force[i, 2]
        if f0 == 0.0 and f1 == 0.0 and f2 == 0.0:
            continue
        lx = link_points[i, 0] - row[0]
        ly = link_points[i, 1] - row[1]
        lz = link_points[i, 2] - row[2]
        fx += f0
        fy += f1
        fz += f2
        tx += ly * f2 - lz * f1
        ty += lz * f0 - lx * f2
        tz += lx * f1 - ly * f0
    wrench[0, 0], wrench[0, 1], wrench[0, 2] = fx + push[0], fy + push[1], fz + push[2]
    wrench[0, 3], wrench[0, 4], wrench[0, 5] = tx + push[3], ty + push[4], tz + push[5]
    scene_step(state, body, wrench, ground_points, owner, plane, law, slip, contacts, h)
    for a in range(18):
        row[a] = state[0, a]


@jit
def rotations_to_quaternions(rotations, out):  # pragma: no cover - compiled
    """:func:`~multifinger.objects.body_state.rotation_to_quaternion` of K rotations.

    Eigen's conversion (the one ``pin.Quaternion(R)`` makes: from the trace,
    or from the largest diagonal entry), normalised, ``w >= 0``.

    Args:
        rotations: (K, 3, 3).
        out: Output unit quaternions (K, 4), ``(x, y, z, w)``.
    """
    q = np.empty(4)
    for n in range(rotations.shape[0]):
        m = rotations[n]
        trace = m[0, 0] + m[1, 1] + m[2, 2]
        if trace > 0.0:
            t = math.sqrt(trace + 1.0)
            q[3] = 0.5 * t
            t = 0.5 / t
            q[0] = (m[2, 1] - m[1, 2]) * t
            q[1] = (m[0, 2] - m[2, 0]) * t
            q[2] = (m[1, 0] - m[0, 1]) * t
        else:
            i = 0
            if m[1, 1] > m[0, 0]:
                i = 1
            if m[2, 2] > m[i, i]:
                i = 2
            j = (i + 1) % 3
            k = (j + 1) % 3
            t = math.sqrt(m[i, i] - m[j, j] - m[k, k] + 1.0)
            q[i] = 0.5 * t
            t = 0.5 / t
            q[3] = (m[k, j] - m[j, k]) * t
            q[j] = (m[j, i] + m[i, j]) * t
            q[k] = (m[k, i] + m[i, k]) * t
        norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        sign = -1.0 if q[3] < 0.0 else 1.0
        for a in range(4):
            out[n, a] = sign * q[a] / norm


__all__ = [
    "BODY_WIDTH",
    "BOX",
    "CAPSULE",
    "CYLINDER",
    "GROUND_WIDTH",
    "MESH",
    "SPHERE",
    "STATE_WIDTH",
    "closest_surface",
    "coulomb_forces",
    "coulomb_point",
    "exp3",
    "integrate_arrays",
    "integrate_bodies",
    "integrate_body",
    "law_parameters",
    "rotations_to_quaternions",
    "scene_step",
    "shape_parameters",
    "soft_point",
    "sphere_contacts",
    "tip_contacts",
    "world_advance",
]
