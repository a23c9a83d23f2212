"""The closest feasible allocation (issue 18, part 4) against independent formulations.

* no normal-force bounds: non-negative least squares on the inscribed
  pyramids' edges (``f_i = R_i V_i lambda_i``, ``lambda >= 0``: the pyramid is
  the cone of its edges), built from the public grasp matrix and contact
  frames, to 1e-6 N;
* with bounds: scipy's SLSQP on the facet form, to 1e-6 N;
* on a feasible problem it produces the wrench and the QP's forces;
* in the closed loop a 1.5 kg box whose mass the controller over-estimates
  (2 kg: no admissible forces under that belief) is held with the closest
  feasible forces and dropped when the last forces are kept; the fallbacks
  are counted and their residual is below the kept forces' residual.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.optimize import minimize, nnls

from multifinger.exceptions import InfeasibleGraspError, SpecError
from multifinger.grasp import (
    QPAllocator,
    contact_frames,
    grasp_matrix,
    pyramid_edges,
    pyramid_facets,
)
from multifinger.grasp.closest_feasible import REGULARIZATION, grasp_length, weights
from multifinger.scenarios import scenario
from multifinger.scenarios.grasp_sections import GraspSpec


def tripod(seed: int, upper: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Three contacts on a sphere of 3 cm around the origin, a random wrench.

    With ``upper`` every contact is on the upper half and pushes down, and the
    wrench lifts: no pushing forces produce it, however much they squeeze.
    """
    rng = np.random.default_rng(seed)
    angles = 2 * np.pi * np.arange(3) / 3 + rng.uniform(-0.3, 0.3, 3)
    lat = rng.uniform(0.3, 0.7, 3) if upper else rng.uniform(-0.4, 0.4, 3)
    outward = np.stack([np.cos(angles) * np.cos(lat), np.sin(angles) * np.cos(lat), np.sin(lat)], 1)
    wrench = np.concatenate([rng.normal(0, 8.0, 3), rng.normal(0, 0.3, 3)])
    if upper:
        wrench[2] = abs(wrench[2]) + 1.0
    return 0.03 * outward, -outward, wrench


def cost_terms(points, normals, wrench):
    """(W G, W w, R) of the closest-feasible objective, from the public grasp matrix."""
    wt = weights(grasp_length(points, np.zeros(3)))
    return wt[:, None] * grasp_matrix(points), wt * wrench, contact_frames(normals)


@pytest.mark.parametrize("seed", range(4))
def test_closest_feasible_equals_nnls_on_the_pyramid_edges(seed: int) -> None:
    points, normals, wrench = tripod(seed, upper=True)
    mu, k = 0.3, 8
    alloc = QPAllocator(3, friction=mu, facets=k)
    forces = alloc.closest_feasible(points, normals, wrench)
    wg, ww, frames = cost_terms(points, normals, wrench)
    edges = pyramid_edges(mu, k).T  # (3, k) in contact frames
    lift = np.zeros((9, 3 * k))  # lambda -> stacked world forces
    for i in range(3):
        lift[3 * i : 3 * i + 3, k * i : k * (i + 1)] = frames[i] @ edges
    a = np.vstack([wg @ lift, np.sqrt(REGULARIZATION) * lift])
    b = np.concatenate([ww, np.zeros(9)])
    lam, _ = nnls(a, b, maxiter=2000)
    expected = (lift @ lam).reshape(3, 3)
    assert np.abs(forces - expected).max() < 1e-6
    # infeasible as posed: the wrench is not met, and solve() says so
    assert np.abs(alloc.last_residual).max() > 0.5
    with pytest.raises(InfeasibleGraspError):
        alloc.solve(points, normals, wrench)
    assert np.allclose(alloc.last_residual, grasp_matrix(points) @ forces.ravel() - wrench)


@pytest.mark.parametrize("seed", range(2))
def test_closest_feasible_with_force_bounds_equals_slsqp(seed: int) -> None:
    points, normals, wrench = tripod(10 + seed)
    mu, k, lo, hi = 0.4, 8, 1.0, 4.0
    alloc = QPAllocator(3, friction=mu, facets=k, min_normal_force=lo, max_normal_force=hi)
    forces = alloc.closest_feasible(points, normals, wrench)
    wg, ww, frames = cost_terms(points, normals, wrench)
    rot = np.zeros((9, 9))
    for i in range(3):
        rot[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = frames[i]
    a = wg @ rot
    facet = pyramid_facets(mu, k)
    rows = np.zeros((3 * k, 9))
    for i in range(3):
        rows[k * i : k * (i + 1), 3 * i : 3 * i + 3] = facet

    def cost(x):
        r = a @ x - ww
        return 0.5 * r @ r + 0.5 * REGULARIZATION * x @ x

    def grad(x):
        return a.T @ (a @ x - ww) + REGULARIZATION * x

    x0 = np.tile([0.0, 0.0, lo], 3)
    res = minimize(
        cost, x0, jac=grad, method="SLSQP",
        bounds=[(None, None), (None, None), (lo, hi)] * 3,
        constraints=[{"type": "ineq", "fun": lambda x: -rows @ x, "jac": lambda x: -rows}],
        options={"ftol": 1e-14, "maxiter": 1000},
    )  # fmt: skip
    # status 8: no descent direction left at ftol 1e-14 (it stops at the optimum)
    assert res.success or res.status == 8, res.message
    expected = (rot @ res.x).reshape(3, 3)
    assert np.abs(forces - expected).max() < 1e-6
    fn = np.einsum("ij,ij->i", forces, normals / np.linalg.norm(normals, axis=1)[:, None])
    assert fn.min() >= lo - 1e-9 and fn.max() <= hi + 1e-9


def test_closest_feasible_of_a_feasible_problem_is_the_qp_answer() -> None:
    points, normals, _ = tripod(3)
    wrench = np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0])
    alloc = QPAllocator(3, friction=0.8, min_normal_force=0.5)
    exact = alloc.solve(points, normals, wrench)
    closest = alloc.closest_feasible(points, normals, wrench)
    assert np.abs(alloc.last_residual).max() < 1e-5
    assert np.abs(closest - exact).max() < 1e-4


def box(on_infeasible: str):
    """A 1.5 kg box in the pinch; the controller believes 2 kg and mu = 0.5, at most 17 N."""
    sc = scenario("pinch-hold")
    obj = dataclasses.replace(sc.object, mass=1.5, size=(0.04, 0.06, 0.06))
    contact = dataclasses.replace(sc.contact, friction=0.8, stiffness=1e4, damping=10.0)
    grasp = dataclasses.replace(
        sc.grasp,
        friction=0.5,
        max_normal_force=17.0,
        object_mass=2.0,
        waypoints=(),
        on_infeasible=on_infeasible,
    )
    return dataclasses.replace(
        sc, duration=0.3, object=obj, contact=contact, grasp=grasp, disturbance=(), substeps=None
    )


def test_a_heavy_box_is_held_with_the_closest_feasible_forces_not_with_the_last_ones() -> None:
    """Believed 2 kg: 19.6 N of friction needed, 2 x 17 x 0.5 cos(pi/8) = 15.7 N admissible."""
    results = {}
    for mode in ("keep", "closest"):
        sc = box(mode)
        results[mode] = sc.summary(sc.run())
    keep, closest = results["keep"], results["closest"]
    assert keep["object"]["dropped"]  # zero forces from the first (infeasible) solve on
    assert keep["allocation"]["fallbacks"] == 0 and keep["allocation"]["failures"] >= 1
    assert not closest["object"]["dropped"]
    assert closest["object"]["max_position_error_mm"] < 15.0
    alloc = closest["allocation"]
    assert alloc["on_infeasible"] == "closest"
    assert alloc["fallbacks"] == alloc["failures"] > 0
    assert alloc["fallback_residual_max_N"] < alloc["kept_residual_max_N"]


def test_on_infeasible_names_its_choices() -> None:
    with pytest.raises(SpecError, match=r"on_infeasible.*'closest' or 'keep'"):
        GraspSpec(on_infeasible="drop")  # type: ignore[arg-type]
