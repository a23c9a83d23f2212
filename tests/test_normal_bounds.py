"""Per-contact normal-force bounds (``ForceAllocator.set_normal_bounds``).

Independent truths:

* scipy's SLSQP on the same QP with per-contact bounds (written in world
  coordinates), every installed backend within 1e-6 N of it and of each other;
* a second formulation: bounds [0, 0] on a contact give the same answer as
  leaving that contact out of the active set;
* bounds equal to the scalars for every contact give the scalar problem's
  answer bit for bit (same process), before and after other bounds were set
  on a persistent (warm-started) backend;
* the answer checks (``check``), the closest feasible forces and the
  diagnosis of an infeasible problem use the per-contact bounds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from multifinger.exceptions import ArgumentError, InfeasibleGraspError
from multifinger.grasp import (
    PinvAllocator,
    QPAllocator,
    check_forces,
    contact_frames,
    grasp_matrix,
    installed_solvers,
)

SOLVERS = installed_solvers()
MU, K = 0.8, 8


def tripod_plus_one() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Four contacts around a 3 cm sphere holding 0.2 kg against gravity, with a torque."""
    angles = np.array([0.0, 2.1, 4.2, 5.5])
    u = np.stack([np.cos(angles), np.sin(angles), 0.2 * np.ones(4)], axis=1)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    wrench = np.array([0.1, -0.05, 0.2 * 9.81, 0.002, -0.001, 0.003])
    return 0.03 * u, -u, wrench


def slsqp(p, normals, w, lower, upper) -> np.ndarray:
    """The allocation QP with per-contact bounds in world coordinates, by SLSQP."""
    frames = contact_frames(normals)
    n = p.shape[0]
    g = grasp_matrix(p)
    phi = 2 * np.pi * np.arange(K) / K + np.pi / K
    rows = []
    for i in range(n):
        t1, t2, nn = frames[i].T
        for ph in phi:
            a = np.zeros(3 * n)
            a[3 * i : 3 * i + 3] = (
                np.cos(ph) * t1 + np.sin(ph) * t2 - MU * math.cos(math.pi / K) * nn
            )
            rows.append(a)
    facets = np.array(rows)
    nsel = np.zeros((n, 3 * n))
    for i in range(n):
        nsel[i, 3 * i : 3 * i + 3] = frames[i][:, 2]
    finite = np.isfinite(upper)
    cons = [
        {"type": "eq", "fun": lambda x: g @ x - w, "jac": lambda x: g},
        {"type": "ineq", "fun": lambda x: -facets @ x, "jac": lambda x: -facets},
        {"type": "ineq", "fun": lambda x: nsel @ x - lower, "jac": lambda x: nsel},
        {"type": "ineq", "fun": lambda x: upper[finite] - nsel[finite] @ x,
         "jac": lambda x: -nsel[finite]},
    ]  # fmt: skip
    x0 = np.linalg.lstsq(g, w, rcond=None)[0]
    res = minimize(lambda x: 0.5 * x @ x, x0, jac=lambda x: x, constraints=cons,
                   method="SLSQP", options={"ftol": 1e-14, "maxiter": 500})  # fmt: skip
    assert res.success, res.message
    return res.x.reshape(n, 3)


LOWER = np.array([0.5, 0.0, 1.5, 0.2])  # [N]
UPPER = np.array([math.inf, 1.0, 6.0, 0.4])  # [N]


def test_every_backend_meets_slsqp_and_the_others_with_per_contact_bounds() -> None:
    p, n, w = tripod_plus_one()
    truth = slsqp(p, n, w, LOWER, UPPER)
    fn_truth = np.einsum("ij,ij->i", truth, n)
    assert fn_truth[1] == pytest.approx(1.0, abs=1e-6)  # the upper bound binds
    assert fn_truth[3] == pytest.approx(0.4, abs=1e-6)
    answers = {}
    for solver in SOLVERS:
        alloc = QPAllocator(4, friction=MU, facets=K, solver=solver)
        plain = alloc.solve(p, n, w)  # a solve with the scalars first: bounds change between
        alloc.set_normal_bounds(LOWER, UPPER)
        f = alloc.solve(p, n, w)
        answers[solver] = f
        assert np.abs(f - truth).max() < 1e-6, solver
        assert alloc.check(p, n, f, w).ok, solver
        assert not alloc.check(p, n, plain, w).ok  # the scalar answer breaks the new bounds
    for a in answers.values():
        for b in answers.values():
            assert np.abs(a - b).max() < 1e-6


@pytest.mark.parametrize("solver", SOLVERS)
def test_zero_bounds_equal_an_inactive_contact(solver: str) -> None:
    p, n, w = tripod_plus_one()
    alloc = QPAllocator(4, friction=MU, facets=K, min_normal_force=0.3, solver=solver)
    out = alloc.solve(p, n, w, active=[True, True, False, True])
    alloc.set_normal_bounds([0.3, 0.3, 0.0, 0.3], [math.inf, math.inf, 0.0, math.inf])
    zero = alloc.solve(p, n, w)
    assert np.abs(zero - out).max() < 1e-6
    assert np.abs(zero[2]).max() < 1e-6


@pytest.mark.parametrize("solver", SOLVERS)
def test_default_bounds_are_bit_identical(solver: str) -> None:
    p, n, w = tripod_plus_one()
    options = dict(friction=MU, facets=K, min_normal_force=0.4, max_normal_force=9.0)
    fresh = QPAllocator(4, solver=solver, **options)
    expected = [fresh.solve(p, n, w * s) for s in (1.0, 1.01, 1.02)]
    # ProxQP's answers differ in the last bits between two fresh problems in one process
    # (Eigen's vectorised paths depend on memory alignment): the same to 1e-12 there
    same = (lambda a, b: np.abs(a - b).max() < 1e-12) if solver == "proxqp" else np.array_equal
    alloc = QPAllocator(4, solver=solver, **options)
    assert same(alloc.solve(p, n, w), expected[0])
    alloc.set_normal_bounds(np.full(4, 0.4), np.full(4, 9.0))  # the scalars: nothing changes
    assert alloc.uniform_bounds
    assert same(alloc.solve(p, n, w * 1.01), expected[1])
    if solver != "daqp":
        return
    # DAQP keeps its warm start across a change of bounds and back: the same numbers
    again = QPAllocator(4, solver=solver, **options)
    again.solve(p, n, w)
    again.set_normal_bounds(LOWER, UPPER)
    again.solve(p, n, w)
    again.clear_normal_bounds()
    back = again.solve(p, n, w * 1.02)
    assert np.abs(back - expected[2]).max() < 1e-9


def test_bounds_survive_a_reset_and_a_pickle() -> None:
    import pickle

    p, n, w = tripod_plus_one()
    alloc = QPAllocator(4, friction=MU, facets=K)
    alloc.set_normal_bounds(LOWER, UPPER)
    f = alloc.solve(p, n, w)
    alloc.reset()
    assert np.abs(alloc.solve(p, n, w) - f).max() < 1e-9
    copy = pickle.loads(pickle.dumps(alloc))
    assert np.abs(copy.solve(p, n, w) - f).max() < 1e-9
    lower, upper = copy.normal_bounds
    assert np.array_equal(lower, LOWER) and np.array_equal(upper, UPPER)


def test_closest_feasible_and_pinv_use_the_per_contact_bounds() -> None:
    p, n, w = tripod_plus_one()
    alloc = QPAllocator(4, friction=MU, facets=K)
    alloc.set_normal_bounds([0.0, 0.0, 0.0, 0.0], [0.5, 0.5, 0.5, 0.5])  # too weak to hold
    with pytest.raises(InfeasibleGraspError) as err:
        alloc.solve(p, n, w)
    assert "max_normal_force" in err.value.constraint
    f = alloc.closest_feasible(p, n, w)
    assert np.einsum("ij,ij->i", f, n).max() <= 0.5 + 1e-6
    bounded = np.linalg.norm(alloc.last_residual)
    alloc.set_normal_bounds([0.0, 0.0, 0.0, 0.0], [0.5, math.inf, 0.5, 0.5])
    f = alloc.closest_feasible(p, n, w)
    fn = np.einsum("ij,ij->i", f, n)
    assert fn[[0, 2, 3]].max() <= 0.5 + 1e-6
    assert fn[1] > 0.5 + 0.1  # the unbounded contact takes more
    assert np.linalg.norm(alloc.last_residual) < bounded - 0.1
    with pytest.raises(InfeasibleGraspError, match=r"\[0.5, inf, 0.5, 0.5\] N \(per contact\)"):
        alloc.solve(p, n, w)
    # the baseline squeezes each contact by its own lower bound: for two opposed contacts
    # the squeeze along the normals is exactly (lower_0 + lower_1) / 2 each
    q = np.array([[-0.03, 0, 0], [0.03, 0, 0]])
    m = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    pinv = PinvAllocator(2, friction=1.0)
    pinv.set_normal_bounds([1.0, 3.0], [math.inf, math.inf])
    f = pinv.solve(q, m, np.zeros(6))
    assert f[:, 0] == pytest.approx([2.0, -2.0])


def test_check_forces_takes_arrays() -> None:
    p, n, w = tripod_plus_one()
    f = QPAllocator(4, friction=MU, facets=K).solve(p, n, w)
    fn = np.einsum("ij,ij->i", f, n)
    ok = check_forces(p, n, f, w, friction=MU, min_normal_force=fn - 0.1, max_normal_force=fn + 0.1)
    assert ok.ok
    upper = np.where(np.arange(4) == 2, fn - 0.05, fn + 0.1)
    bad = check_forces(p, n, f, w, friction=MU, min_normal_force=fn - 0.1, max_normal_force=upper)
    assert bad.violations == (
        f"contact 2 normal force {fn[2]:.6g} N > max_normal_force {fn[2] - 0.05:g} N",
    )


@pytest.mark.parametrize(
    ("lower", "upper", "match"),
    [
        ([-0.1, 0, 0, 0], [1, 1, 1, 1], r"lower\[0\].*a finite number >= 0"),
        ([0, 0, math.nan, 0], [1, 1, 1, 1], r"lower\[2\]"),
        ([0, 0, math.inf, 0], [1, 1, 1, 1], r"lower\[2\]"),
        ([0, 2, 0, 0], [1, 1, 1, 1], r"upper\[1\].*>= lower\[1\] = 2"),
        ([0, 0, 0, 0], [1, 1, 1, math.nan], r"upper\[3\]"),
        ([0, 0, 0], [1, 1, 1, 1], r"lower.*4 lower bounds"),
        ([0, 0, 0, 0], [[1, 1], [1, 1]], r"upper.*4 upper bounds"),
        (["a", 0, 0, 0], [1, 1, 1, 1], r"lower.*real numbers"),
    ],
)
def test_bad_bounds_name_the_field(lower, upper, match: str) -> None:
    alloc = QPAllocator(4, friction=MU)
    with pytest.raises(ArgumentError, match=match):
        alloc.set_normal_bounds(lower, upper)
    assert alloc.uniform_bounds  # nothing changed
