"""Contact-force allocation against closed forms, analytic bounds and a second solver.

* two opposed contacts holding a weight: tangential mg/2 each, normal force
  from the pyramid facet the tangential force meets, or min_normal_force;
* three contacts at 120 degrees with the squeeze binding: f_i = f_min n_i + mg/3 e_z;
* infeasibility exactly at the analytic limits of max_normal_force and mu,
  with the constraint named;
* every installed backend against scipy's SLSQP (whose first QP subproblem is
  this exact QP, since the objective's Hessian is I) to 1e-6 N over random
  feasible problems; the persistent OSQP against one-shot solves;
* every answer in the true Coulomb cone with G f = w; inactive contacts at 0;
* no failed solve over a slowly varying 1 kHz sequence.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

from multifinger.exceptions import ArgumentError, InfeasibleGraspError
from multifinger.grasp import (
    ALLOCATORS,
    DEFAULT_SOLVER,
    PinvAllocator,
    QPAllocator,
    allocate_forces,
    contact_frames,
    friction_margin,
    grasp_matrix,
    installed_solvers,
    make_allocator,
    pyramid_edges,
    qp_allocator,
)

SOLVERS = installed_solvers()
G = 9.81  # [m/s^2]


def opposed(radius: float = 0.03) -> tuple[np.ndarray, np.ndarray]:
    """Two fingertips squeezing an object along x, normals into it."""
    return np.array([[-radius, 0, 0], [radius, 0, 0]]), np.array([[1.0, 0, 0], [-1.0, 0, 0]])


def required_normal(
    normals: np.ndarray, tangent: np.ndarray, ft: float, mu: float, k: int
) -> float:
    """Smallest f_n that holds a tangential force ft along ``tangent`` in every pyramid.

    Facet j of the pyramid reads cos(phi_j) f_t1 + sin(phi_j) f_t2 <= mu cos(pi/k) f_n, so
    a tangential force of angle psi in the contact frame needs
    f_n >= ft max_j cos(phi_j - psi) / (mu cos(pi/k)).
    """
    need = 0.0
    phi = 2 * np.pi * np.arange(k) / k + np.pi / k
    for frame in contact_frames(normals):
        psi = math.atan2(tangent @ frame[:, 1], tangent @ frame[:, 0])
        need = max(need, ft * np.cos(phi - psi).max() / (mu * math.cos(math.pi / k)))
    return need


# ---------------------------------------------------------------- closed forms
@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize(("k", "tilt"), [(4, 0.0), (8, 0.0), (7, 0.0), (8, 0.3), (5, 1.1)])
def test_two_opposed_contacts_hold_a_weight(solver: str, k: int, tilt: float) -> None:
    mass, mu = 0.2, 0.6  # [kg]
    p, n = opposed()
    up = np.array([0.0, -math.sin(tilt), math.cos(tilt)])  # gravity rotated about x
    w = np.r_[mass * G * up, 0, 0, 0]  # the fingers carry the weight
    need = required_normal(n, up, mass * G / 2, mu, k)
    for f_min in (0.0, 0.5 * need, 2.0 * need):
        alloc = QPAllocator(2, friction=mu, facets=k, min_normal_force=f_min, solver=solver)
        f = alloc.solve(p, n, w)
        fn = (f * n).sum(axis=1)
        assert np.allclose(fn, max(f_min, need), rtol=1e-7, atol=1e-7)
        assert np.allclose(f - fn[:, None] * n, mass * G / 2 * up, atol=1e-7)


def test_the_edge_and_facet_cases_of_the_opposed_grasp() -> None:
    # k even: the vertical tangent lies on an edge of both pyramids -> f_n = mg / (2 mu);
    # k odd: on a facet centre of contact 0's -> f_n = mg / (2 mu cos(pi/k))
    p, n = opposed()
    w = np.array([0, 0, 2.0, 0, 0, 0])
    for k, expected in ((8, 1.0 / 0.5), (7, 1.0 / (0.5 * math.cos(math.pi / 7)))):
        f = allocate_forces(p, n, w, friction=0.5, facets=k)
        assert (f * n).sum(axis=1) == pytest.approx([expected, expected], rel=1e-9)


@pytest.mark.parametrize("solver", SOLVERS)
def test_three_contacts_at_120_degrees_with_the_squeeze_binding(solver: str) -> None:
    mass, mu, f_min, r = 0.3, 0.8, 2.0, 0.04
    ang = 2 * np.pi * np.arange(3) / 3 + 0.2
    p = r * np.c_[np.cos(ang), np.sin(ang), np.zeros(3)]
    n = -p / r
    w = np.array([0, 0, mass * G, 0, 0, 0])
    f = QPAllocator(3, friction=mu, min_normal_force=f_min, solver=solver).solve(p, n, w)
    assert np.allclose(f, f_min * n + mass * G / 3 * np.array([0, 0, 1.0]), atol=1e-7)
    # friction binding (no squeeze): the true cone bounds each normal force from below
    f = QPAllocator(3, friction=mu, facets=64, solver=solver).solve(p, n, w)
    assert ((f * n).sum(axis=1) >= mass * G / 3 / mu - 1e-7).all()
    assert np.allclose(f[:, 2], mass * G / 3, atol=1e-7)  # torque balance fixes the verticals


# ---------------------------------------------------------------- infeasibility at the limit
def test_max_normal_force_just_below_and_above_the_need() -> None:
    p, n = opposed()
    w = np.array([0, 0, 3.0, 0, 0, 0])
    need = required_normal(n, np.array([0, 0, 1.0]), 1.5, 0.5, 8)
    ok = QPAllocator(2, friction=0.5, max_normal_force=need * (1 + 1e-4)).solve(p, n, w)
    assert (ok * n).sum(axis=1) == pytest.approx([need, need], rel=1e-7)
    alloc = QPAllocator(2, friction=0.5, max_normal_force=need * (1 - 1e-4))
    with pytest.raises(InfeasibleGraspError, match=r"needs max_normal_force >= 3 N") as err:
        alloc.solve(p, n, w)
    # with a force limit, friction and the limit bind together: either relaxed is enough
    assert err.value.constraint == "friction+max_normal_force"


def test_an_undiagnosed_failure_is_the_same_verdict_without_the_linear_programs(
    monkeypatch,
) -> None:
    p, n = opposed()
    w = np.array([0, 0, 3.0, 0, 0, 0])
    need = required_normal(n, np.array([0, 0, 1.0]), 1.5, 0.5, 8)
    verdicts = []
    for limit in (need * (1 + 1e-4), need * (1 - 1e-4)):
        alloc = QPAllocator(2, friction=0.5, max_normal_force=limit)
        try:
            diagnosed = alloc.solve(p, n, w)
        except InfeasibleGraspError as e:
            verdicts.append(e.constraint)
            with monkeypatch.context() as m:  # the diagnosis (linear programs) is not run
                m.setattr(qp_allocator, "explain", _no_diagnosis)
                with pytest.raises(InfeasibleGraspError, match=r"\(undiagnosed\): backend 'daqp'"):
                    alloc.solve(p, n, w, diagnose=False)
        else:  # feasible: the same forces
            verdicts.append("ok")
            assert np.array_equal(alloc.solve(p, n, w, diagnose=False), diagnosed)
    assert verdicts == ["ok", "friction+max_normal_force"]


def _no_diagnosis(*args: object) -> None:
    raise AssertionError("diagnose=False ran the diagnosis")


def test_friction_just_below_and_above_the_need() -> None:
    f_max = 4.0
    p, n = opposed()
    w = np.array([0, 0, 3.0, 0, 0, 0])
    mu_need = required_normal(n, np.array([0, 0, 1.0]), 1.5, 1.0, 8) / f_max  # need ~ 1/mu
    QPAllocator(2, friction=mu_need * (1 + 1e-4), max_normal_force=f_max).solve(p, n, w)
    with pytest.raises(InfeasibleGraspError, match="friction") as err:
        QPAllocator(2, friction=mu_need * (1 - 1e-4), max_normal_force=f_max).solve(p, n, w)
    assert err.value.constraint == "friction+max_normal_force"
    assert "1.000" in err.value.detail  # needs ~1.0001 x the given mu


@pytest.mark.parametrize("solver", SOLVERS)
def test_friction_alone_binds_when_squeezing_cannot_help(solver: str) -> None:
    # two contacts on the same face (normals +z): the normal forces are fixed by the wrench,
    # the tangential push along x (an edge of both pyramids) needs mu >= F_t / F_n exactly
    p = np.array([[-0.02, 0, 0], [0.02, 0, 0]])
    n = np.array([[0, 0, 1.0], [0, 0, 1.0]])
    w = np.array([1.0, 0, 2.0, 0, 0, 0])
    f = QPAllocator(2, friction=0.5 * (1 + 1e-6), solver=solver).solve(p, n, w)
    assert np.allclose(f, [[0.5, 0, 1.0], [0.5, 0, 1.0]], atol=1e-7)
    with pytest.raises(InfeasibleGraspError) as err:
        QPAllocator(2, friction=0.5 * (1 - 1e-4), solver=solver).solve(p, n, w)
    assert err.value.constraint == "friction"


@pytest.mark.parametrize(
    ("wrench", "f_min", "f_max", "constraint", "match"),
    [
        ([0, 0, 10.0], 0.0, 9.99, "max_normal_force", r"needs max_normal_force >= 10 N"),
        ([0, 0, 1.0], 2.0, math.inf, "min_normal_force", r"min_normal_force = 2 N"),
        ([0, 0, -1.0], 0.0, math.inf, "wrench", r"needs a contact to pull"),
    ],
)
def test_single_contact_limits(wrench, f_min, f_max, constraint: str, match: str) -> None:
    p = np.array([[0.0, 0.0, -0.01]])
    n = np.array([[0.0, 0.0, 1.0]])
    w = np.r_[wrench, np.cross(p[0], wrench)]
    alloc = QPAllocator(1, friction=0.5, min_normal_force=f_min, max_normal_force=f_max)
    with pytest.raises(InfeasibleGraspError, match=match) as err:
        alloc.solve(p, n, w)
    assert err.value.constraint == constraint


def test_min_and_max_bind_together() -> None:
    p, n = opposed()
    w = np.array([5.0, 0, 0, 0, 0, 0])  # push along +x: f_n0 - f_n1 = 5
    with pytest.raises(InfeasibleGraspError) as err:
        QPAllocator(2, friction=1.0, min_normal_force=2.0, max_normal_force=6.0).solve(p, n, w)
    assert err.value.constraint == "min_normal_force+max_normal_force"
    f = QPAllocator(2, friction=1.0, min_normal_force=2.0, max_normal_force=7.0).solve(p, n, w)
    assert np.allclose((f * n).sum(axis=1), [7.0, 2.0], atol=1e-7)


@pytest.mark.parametrize("solver", SOLVERS)
def test_torque_about_the_line_of_two_contacts_is_a_wrench_error(solver: str) -> None:
    p, n = opposed()
    alloc = QPAllocator(2, friction=1.0, solver=solver)
    with pytest.raises(InfeasibleGraspError, match="collinear") as err:
        alloc.solve(p, n, [0, 0, 0, 0.01, 0, 0])  # torque about x, the line of the contacts
    assert err.value.constraint == "wrench"
    with pytest.raises(InfeasibleGraspError, match="range of the grasp matrix") as err:
        PinvAllocator(2, friction=1.0).solve(p, n, [0, 0, 0, 0.01, 0, 0])
    assert err.value.constraint == "wrench"


# ---------------------------------------------------------------- against a second solver
def random_feasible(r: np.random.Generator, n: int) -> dict:
    """A random grasp and a wrench made from forces strictly inside the pyramids."""
    u = r.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    p = 0.04 * u + r.normal(size=(n, 3)) * 0.005
    normals = -u + r.normal(size=(n, 3)) * 0.2
    mu = r.uniform(0.3, 1.0, n)
    k = int(r.choice([4, 6, 8]))
    f_min = float(r.choice([0.0, r.uniform(0.1, 1.0)]))
    frames = contact_frames(normals)
    f = np.empty((n, 3))
    for i in range(n):
        lam = r.uniform(0.05, 1.0, k) * r.uniform(0.5, 5.0)
        local = lam @ pyramid_edges(mu[i], k)
        local *= max(1.0, 1.1 * f_min / local[2])
        f[i] = frames[i] @ local
    fn = (f * frames[:, :, 2]).sum(axis=1)
    f_max = float(r.choice([math.inf, 1.5 * fn.max()]))
    w = grasp_matrix(p) @ f.ravel()
    return dict(points=p, normals=normals, wrench=w, friction=mu, facets=k,
                min_normal_force=f_min, max_normal_force=f_max)  # fmt: skip


def slsqp(problem: dict) -> np.ndarray:
    """The same QP written in world coordinates for scipy's SLSQP."""
    p, w, mu, k = problem["points"], problem["wrench"], problem["friction"], problem["facets"]
    frames = contact_frames(problem["normals"])
    n = p.shape[0]
    g = grasp_matrix(p)
    u, sv, _ = np.linalg.svd(g)  # SLSQP wants independent equalities (rank 5 for 2 contacts)
    rank = int((sv > 1e-10 * sv[0]).sum())
    g, w = u[:, :rank].T @ g, u[:, :rank].T @ w
    phi = 2 * np.pi * np.arange(k) / k + np.pi / k
    rows = []  # rows a with a . f <= 0: the facets written with world-frame tangents
    for i in range(n):
        t1, t2, nn = frames[i].T
        for ph in phi:
            a = np.zeros(3 * n)
            a[3 * i : 3 * i + 3] = (
                np.cos(ph) * t1 + np.sin(ph) * t2 - mu[i] * math.cos(math.pi / k) * nn
            )
            rows.append(a)
    facets = np.array(rows)
    nsel = np.zeros((n, 3 * n))
    for i in range(n):
        nsel[i, 3 * i : 3 * i + 3] = frames[i][:, 2]
    cons = [
        {"type": "eq", "fun": lambda x: g @ x - w, "jac": lambda x: g},
        {"type": "ineq", "fun": lambda x: -facets @ x, "jac": lambda x: -facets},
        {"type": "ineq", "fun": lambda x: nsel @ x - problem["min_normal_force"],
         "jac": lambda x: nsel},
    ]  # fmt: skip
    if math.isfinite(problem["max_normal_force"]):
        cons.append({"type": "ineq", "fun": lambda x: problem["max_normal_force"] - nsel @ x,
                     "jac": lambda x: -nsel})  # fmt: skip
    x0 = np.linalg.lstsq(g, w, rcond=None)[0]
    res = minimize(lambda x: 0.5 * x @ x, x0, jac=lambda x: x, constraints=cons,
                   method="SLSQP", options={"ftol": 1e-13, "maxiter": 500})  # fmt: skip
    assert res.success, res.message
    return res.x.reshape(n, 3)


@pytest.mark.parametrize("solver", SOLVERS)
def test_every_backend_matches_slsqp(solver: str) -> None:
    r = np.random.default_rng(7)
    worst = 0.0
    for trial in range(60):
        problem = random_feasible(r, int(r.integers(2, 6)))
        geometry = {key: problem.pop(key) for key in ("points", "normals", "wrench")}
        alloc = QPAllocator(len(geometry["points"]), solver=solver, **problem)
        f = alloc.solve(**geometry)
        truth = slsqp({**geometry, **problem})
        worst = max(worst, float(np.abs(f - truth).max()))
        assert np.abs(f - truth).max() < 1e-6, f"trial {trial}"
    assert worst < 1e-6


def test_persistent_osqp_agrees_with_one_shot_solves() -> None:
    base = random_feasible(np.random.default_rng(11), 4)
    opts = {
        key: base[key] for key in ("friction", "facets", "min_normal_force", "max_normal_force")
    }
    alloc = QPAllocator(4, solver="osqp", **opts)
    for step in range(200):  # the whole feasible grasp turning slowly about x
        angle = 1e-3 * step
        c, s = math.cos(angle), math.sin(angle)
        rot = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
        p, n = base["points"] @ rot.T, base["normals"] @ rot.T
        w = np.r_[rot @ base["wrench"][:3], rot @ base["wrench"][3:]]
        f = alloc.solve(p, n, w)
        once = allocate_forces(p, n, w, solver="osqp", **opts)
        exact = allocate_forces(p, n, w, solver="daqp", **opts)
        assert np.abs(f - once).max() < 1e-6 and np.abs(f - exact).max() < 1e-6


# ---------------------------------------------------------------- properties
@settings(max_examples=60, deadline=None)
@given(n=st.integers(2, 5), seed=st.integers(0, 2**31), solver=st.sampled_from(SOLVERS))
def test_answers_are_in_the_true_cone_and_produce_the_wrench(
    n: int, seed: int, solver: str
) -> None:
    problem = random_feasible(np.random.default_rng(seed), n)
    geometry = {key: problem.pop(key) for key in ("points", "normals", "wrench")}
    alloc = QPAllocator(n, solver=solver, **problem)
    f = alloc.solve(**geometry)
    assert np.abs(grasp_matrix(geometry["points"]) @ f.ravel() - geometry["wrench"]).max() < 1e-6
    margin = friction_margin(geometry["normals"], f, problem["friction"])
    assert margin.min() > -1e-6  # the TRUE cone |f_t| <= mu f_n (the pyramid is inscribed)
    assert alloc.check(geometry["points"], geometry["normals"], f, geometry["wrench"]).ok


@pytest.mark.parametrize("solver", SOLVERS)
def test_inactive_contacts_get_exactly_zero(solver: str) -> None:
    r = np.random.default_rng(5)
    problem = random_feasible(r, 3)
    p, n = problem["points"], problem["normals"]
    extra_p = np.vstack([p, r.normal(size=(2, 3)) * 0.04])
    extra_n = np.vstack([n, r.normal(size=(2, 3))])
    active = np.array([True, True, True, False, False])
    opts = {key: problem[key] for key in ("facets", "min_normal_force", "max_normal_force")}
    mu = np.r_[problem["friction"], 0.5, 0.5]
    alloc = QPAllocator(5, friction=mu, solver=solver, **opts)
    for _ in range(3):  # also after the active set changes back and forth
        f = alloc.solve(extra_p, extra_n, problem["wrench"], active=active)
        assert np.array_equal(f[3:], np.zeros((2, 3)))
        alone = QPAllocator(3, friction=problem["friction"], solver="quadprog", **opts)
        assert np.abs(f[:3] - alone.solve(p, n, problem["wrench"])).max() < 1e-6
        # all five active in between: each pushes along its normal, inside every bound
        push = min(max(1.0, opts["min_normal_force"]), opts["max_normal_force"])
        unit = contact_frames(extra_n)[:, :, 2]
        f_all = alloc.solve(extra_p, extra_n, grasp_matrix(extra_p) @ (push * unit).ravel())
        assert np.abs(f_all[3:]).max() > 0.0
    pinv = PinvAllocator(5, friction=mu).solve(extra_p, extra_n, problem["wrench"], active=active)
    assert np.array_equal(pinv[3:], np.zeros((2, 3)))


@pytest.mark.parametrize("solver", SOLVERS)
def test_no_failures_over_a_slowly_varying_sequence(solver: str) -> None:
    # a 0.3 kg object held by three fingertips while gravity turns slowly (a 1 kHz loop)
    steps = 2000 if solver in ("daqp", "quadprog") else 400
    ang = 2 * np.pi * np.arange(3) / 3
    p0 = 0.04 * np.c_[np.cos(ang), np.sin(ang), np.zeros(3)]
    alloc = QPAllocator(3, friction=0.8, min_normal_force=1.0, max_normal_force=30.0, solver=solver)
    for step in range(steps):
        t = step * 1e-3
        wobble = 0.002 * np.sin(2 * np.pi * 1.5 * t + np.arange(3))[:, None]
        p = p0 * (1 + wobble)
        gravity = 0.3 * G * np.array([math.sin(0.5 * t), 0.2 * math.sin(t), -math.cos(0.5 * t)])
        w = np.r_[-gravity, 0.005 * math.sin(3 * t), 0, 0]
        f = alloc.solve(p, -p, w)
        assert alloc.check(p, -p, f, w).ok


# ---------------------------------------------------------------- pinv baseline
def test_pinv_is_the_pseudo_inverse_plus_a_null_space_squeeze() -> None:
    p, n = opposed()
    w = np.array([0, 0, 3.0, 0, 0, 0])
    f = PinvAllocator(2, friction=0.5, min_normal_force=4.0).solve(p, n, w)
    # opposed contacts: the squeeze is internal, so it is min_normal_force along each normal
    assert np.allclose(f, 4.0 * n + [0, 0, 1.5], atol=1e-12)
    # no cone enforcement: with a weak squeeze it slips, and check() says so
    weak = PinvAllocator(2, friction=0.5, min_normal_force=1.0)
    f = weak.solve(p, n, w)
    report = weak.check(p, n, f, w)
    assert not report.ok and "outside the friction cone" in report.violations[0]
    assert np.allclose(report.friction_margin, 0.5 * 1.0 - 1.5)


# ---------------------------------------------------------------- API and errors
def test_registry_and_names() -> None:
    assert {"qp", "pinv"} <= set(ALLOCATORS)
    qp = make_allocator("qp", 3, friction=0.5)
    assert isinstance(qp, QPAllocator) and qp.name == "qp" and qp.solver == DEFAULT_SOLVER
    assert make_allocator("pinv", 2, friction=0.5).solver == "numpy.linalg.pinv"
    with pytest.raises(ArgumentError, match=r"name = 'lp' is invalid: one of 'pinv', 'qp'"):
        make_allocator("lp", 3, friction=0.5)
    with pytest.raises(ArgumentError, match=r"solver = 'gurobi' is invalid: .*'daqp'"):
        QPAllocator(3, friction=0.5, solver="gurobi")


P3 = np.array([[0.04, 0, 0], [-0.02, 0.035, 0], [-0.02, -0.035, 0]])
W = np.array([0, 0, 1.0, 0, 0, 0])


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: QPAllocator(3, friction=-0.1), r"friction = \[-0\.1, .*mu >= 0"),
        (lambda: QPAllocator(3, friction=0.5, facets=2), r"facets = 2 .*integer >= 3"),
        (
            lambda: QPAllocator(3, friction=0.5, min_normal_force=2, max_normal_force=1),
            r"min_normal_force = 2 is invalid: at most max_normal_force = 1 N",
        ),
        (
            lambda: QPAllocator(3, friction=0.5, max_normal_force=-1),
            r"max_normal_force = -1 is invalid: a number >= 0",
        ),
        (lambda: QPAllocator(0, friction=0.5), r"n_contacts = 0 .*>= 1"),
        (
            lambda: QPAllocator(3, friction=0.5).solve(P3, [[1, 0, 0]] * 2 + [[0, 0, 0]], W),
            r"normals\[2\] = \[0\.0, 0\.0, 0\.0\] is invalid: a nonzero vector",
        ),
        (
            lambda: QPAllocator(3, friction=0.5).solve(P3[:2], -P3[:2], W),
            r"points = 'array of shape \(2, 3\)' is invalid: an \(3, 3\) array",
        ),
        (
            lambda: QPAllocator(3, friction=0.5).solve(P3, -P3, [0, 0, 1]),
            r"wrench = \[0\.0, 0\.0, 1\.0\] is invalid: a finite 6-vector",
        ),
        (
            lambda: QPAllocator(3, friction=0.5).solve(P3, -P3, [0, 0, np.nan, 0, 0, 0]),
            r"wrench = .*nan.* is invalid",
        ),
        (
            lambda: QPAllocator(3, friction=0.5).solve(np.where(P3 == 0, np.nan, P3), -P3, W),
            r"points = .* is invalid: finite numbers",
        ),
        (
            lambda: QPAllocator(3, friction=0.5).solve(P3, -P3, W, active=[1, 0, 1]),
            r"active = \[1, 0, 1\] is invalid: None or a boolean array",
        ),
        (lambda: allocate_forces(P3, -P3, W, friction=0.5, solver="nope"), r"solver = 'nope'"),
        (
            lambda: allocate_forces(P3, -P3, W, friction=0.5, min_normal_force=np.nan),
            r"min_normal_force = nan is invalid",
        ),
    ],
)
def test_invalid_arguments_name_the_argument(call, match: str) -> None:
    with pytest.raises(ArgumentError, match=match):
        call()


# ---------------------------------------------------------------- outward normals (issue 16)
def test_normals_pointing_out_of_the_object_are_refused_naming_the_contact() -> None:
    # contact 1's normal flipped: it points away from the sphere's centre
    normals = -P3 / np.linalg.norm(P3, axis=1)[:, None]
    flipped = normals.copy()
    flipped[1] *= -1.0
    # unchecked, the flipped grasp is solved, and contact 1 pulls on the real sphere
    pulled = allocate_forces(P3, flipped, W, friction=1.0, allow_outward_normals=True)
    assert pulled[1] @ normals[1] < -0.1  # [N]
    with pytest.raises(
        ArgumentError, match=r"argument normals\[1\] = .* points away from center = \[0.0, 0.0"
    ):
        allocate_forces(P3, flipped, W, friction=1.0, center=np.zeros(3))
    # without a center, the contacts' centroid (inside any convex object) decides
    with pytest.raises(ArgumentError, match=r"normals\[1\] .* points away from the other contac"):
        allocate_forces(P3, flipped, W, friction=1.0)
    f = allocate_forces(P3, normals, W, friction=0.5, center=np.zeros(3))
    assert ((f * normals).sum(axis=1) >= -1e-9).all()  # inward normals: every contact pushes


def test_outward_normals_are_allowed_only_on_request() -> None:
    # a non-convex object (a ring held from inside): the flag skips the check
    normals = P3 / np.linalg.norm(P3, axis=1)[:, None]  # out of the centre, into the ring
    f = allocate_forces(P3, normals, W, friction=0.5, allow_outward_normals=True)
    assert np.allclose(f.sum(axis=0), W[:3], atol=1e-7)
    with pytest.raises(ArgumentError, match=r"allow_outward_normals = 'yes' is invalid: True o"):
        allocate_forces(P3, normals, W, friction=0.5, allow_outward_normals="yes")


def test_two_contacts_on_one_face_pass_the_centroid_check() -> None:
    # both normals along +z at z = 0: n . (centroid - p) = 0 exactly, a valid convex grasp
    points = np.array([[-0.01, 0, 0], [0.01, 0, 0]])
    normals = np.array([[0, 0, 1.0], [0, 0, 1.0]])
    f = allocate_forces(points, normals, [0, 0, 1.0, 0, 0, 0], friction=0.5)
    assert np.allclose(f.sum(axis=0), [0, 0, 1.0], atol=1e-7)
