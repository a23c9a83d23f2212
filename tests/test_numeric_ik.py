"""Fingertip IK by damped least squares (trajectory/numeric_ik.py), against forward kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from multifinger import HandModel, preset
from multifinger.exceptions import UnreachableTargetError
from multifinger.trajectory import solve_fingertips


@pytest.fixture(scope="module")
def hand():
    return HandModel.from_spec(preset("three"))


def test_a_reachable_target_is_reached_and_the_jacobian_is_the_answers(hand):
    q_true = np.full(hand.nq, 0.6) + 0.1 * np.arange(hand.nq) / hand.nq
    targets = hand.fingertip_positions(q_true)
    jac = np.empty((3 * hand.n_fingers, hand.nv))
    q = solve_fingertips(hand, np.full(hand.nq, 0.5), targets, tolerance=1e-10, jacobian_out=jac)
    assert np.abs(hand.fingertip_positions(q) - targets).max() <= 1e-10
    assert np.allclose(jac, hand.fingertip_jacobians(q).reshape(jac.shape), atol=1e-8)


def test_targets_out_of_reach_stop_at_the_least_squares_answer(hand):
    """A planar finger asked 1 mm out of its plane: the in-plane part is met, the rest is not."""
    q0 = np.full(hand.nq, 0.7)
    tips = hand.fingertip_positions(q0)
    jac = hand.fingertip_jacobians(q0)[0]
    u, s, _ = np.linalg.svd(jac)
    out_of_plane = u[:, -1] if s[-1] < 1e-9 else None
    if out_of_plane is None:
        pytest.skip("this preset's finger is not planar")
    targets = tips.copy()
    targets[0] += 1e-3 * out_of_plane
    q = solve_fingertips(hand, q0, targets, iterations=200, strict=False)
    miss = hand.fingertip_positions(q)[0] - targets[0]
    assert abs(abs(miss @ out_of_plane) - 1e-3) < 1e-5  # the out-of-plane millimetre stays
    with pytest.raises(UnreachableTargetError):
        solve_fingertips(hand, q0, targets, iterations=200)


def test_a_miss_out_of_reach_stops_when_the_error_stops_falling(hand, monkeypatch):
    """An in-plane move plus an out-of-plane miss: a few iterations, not all 200."""
    import multifinger.trajectory.numeric_ik as ik

    q0 = np.full(hand.nq, 0.7)
    jac = hand.fingertip_jacobians(q0)[0]
    u, _, _ = np.linalg.svd(jac)
    targets = hand.fingertip_positions(q0)
    targets[0] += 2e-3 * u[:, 0] + 1e-3 * u[:, -1]  # 2 mm it can follow, 1 mm it cannot
    calls = []
    real = ik.pin.computeJointJacobians
    monkeypatch.setattr(ik.pin, "computeJointJacobians", lambda *a: calls.append(1) or real(*a))
    q = solve_fingertips(hand, q0, targets, iterations=200, strict=False)
    miss = hand.fingertip_positions(q)[0] - targets[0]
    assert abs(miss @ u[:, 0]) < 1e-9  # the reachable part is met
    assert abs(abs(miss @ u[:, -1]) - 1e-3) < 2e-5
    assert 2 <= len(calls) <= 8, len(calls)


def test_it_converges_from_the_stretched_singular_pose(hand):
    """Every finger straight (q = 0: its Jacobian is rank 2) to a bent grasp 0.8 rad away."""
    q_true = np.tile([0.3, 0.8, 0.6], hand.n_fingers)
    targets = hand.fingertip_positions(q_true)
    q = solve_fingertips(hand, np.zeros(hand.nq), targets, iterations=100)
    assert np.abs(hand.fingertip_positions(q) - targets).max() <= 1e-9


# ------------------------------------------------------------ the compiled arithmetic
@pytest.mark.parametrize("widths", [(3, 3, 3), (4, 4, 4, 4), (2, 3, 4)], ids=str)
@pytest.mark.parametrize("rank_deficient", [False, True])
def test_block_pseudo_inverse_is_numpys(widths, rank_deficient):
    """Block by block, numpy's pinv (planar fingers: rank 2 blocks; the Allegro's 3 x 4)."""
    from multifinger.trajectory.numeric_ik import fingertip_pinv

    rng = np.random.default_rng(len(widths) + rank_deficient)
    stops = np.cumsum(widths)
    slices = tuple(slice(int(b - w), int(b)) for w, b in zip(widths, stops))
    jac = np.zeros((3 * len(widths), int(stops[-1])))
    for k, s in enumerate(slices):
        block = rng.normal(size=(3, s.stop - s.start))
        if rank_deficient:
            block[2] = 0.3 * block[0] - 2.0 * block[1]
        jac[3 * k : 3 * k + 3, s] = block
    want = np.linalg.pinv(jac, rcond=1e-8)  # block diagonal: the whole matrix's pinv
    assert np.allclose(fingertip_pinv(jac, slices), want, rtol=1e-10, atol=1e-12)


def test_one_gauss_newton_step_is_the_damped_least_squares_formula():
    from multifinger.trajectory.ik_kernels import CONTINUE, LEAST_SQUARES, REACHED, STALLED
    from multifinger.trajectory.ik_kernels import gauss_newton_step as step

    rng = np.random.default_rng(7)
    jac, r, q = rng.normal(size=(6, 5)), 1e-3 * rng.normal(size=6), rng.normal(size=5)
    want = q + jac.T @ np.linalg.solve(jac @ jac.T + 1e-4 * np.eye(6), r)
    got = q.copy()
    assert step(jac, r, got, 1e-4, 1.0, 1e-14, 1e-9, 1e-13) == (CONTINUE, np.abs(r).max())
    assert np.allclose(got, want, rtol=1e-12, atol=1e-15)
    got = q.copy()  # a bounded step: the same direction, its largest joint change 1e-4 rad
    step(jac, r, got, 1e-4, 1e-4, 1e-14, 1e-9, 1e-13)
    assert np.allclose((got - q) / 1e-4, (want - q) / np.abs(want - q).max(), atol=1e-12)
    got = q.copy()
    assert step(jac, r, got, 1e-4, 1.0, 1e-14, 1e-2, 1e-13)[0] == REACHED
    assert step(jac, np.zeros(6), got, 1e-4, 1.0, 1e-14, -1.0, 1e-13)[0] == LEAST_SQUARES
    assert step(jac, r, got, 1e-4, 1.0, 1e-14, 1e-9, 1.0)[0] == STALLED
    assert np.allclose(got, want, rtol=1e-12, atol=1e-15)  # only the stalled step moved q


@pytest.mark.parametrize("name", ["five-finger-hold", "pinch-hold"])
def test_a_moving_grasps_ik_over_a_block_is_its_ik_step_by_step(name):
    """GraspController._ik_along over a block (a move, then the targets held: the IK
    skipped and its answer reused) equals the same steps bound one at a time (each
    solved from the last, across blocks), bit for bit on this machine; the answers
    put the fingertips on the reachable part of the targets."""
    from multifinger.control.controller import ControlPlan
    from multifinger.scenarios import scenario

    sim, _ = scenario(name).build()
    ctrl, model = sim.controller, sim.plant
    k_steps, n = 12, model.n_fingers
    q_plan = np.tile(sim.reference.sample(np.zeros(1))[0], (k_steps, 1))
    x_plan = np.tile(model.fingertip_positions(q_plan[0]), (k_steps, 1, 1))
    zeros = np.zeros_like(q_plan)
    plan = ControlPlan(np.arange(k_steps) * 1e-3, q_plan, zeros, zeros, x_plan, x_plan * 0)
    lift = np.minimum(np.arange(k_steps), 5)[:, None, None] * np.array([2e-5, -1e-5, 3e-5])
    x_d = x_plan + lift  # moves for five steps, then holds
    tip_v = np.broadcast_to(np.array([0.02, -0.01, 0.03]), (k_steps, n, 3)).copy()
    tip_a = 0.5 * tip_v
    moving = np.ones(k_steps, dtype=bool)
    whole = ctrl._ik_along(plan, moving, x_d, tip_v, tip_a, None)
    before, rows = None, []
    for k in range(k_steps):
        one = ControlPlan(plan.t[k : k + 1], q_plan[k : k + 1], zeros[k : k + 1],
                          zeros[k : k + 1], x_plan[k : k + 1], x_plan[k : k + 1] * 0)  # fmt: skip
        got = ctrl._ik_along(one, moving[:1], x_d[k : k + 1], tip_v[k : k + 1],
                             tip_a[k : k + 1], before)  # fmt: skip
        rows.append(got)
        before = (got[0][0].copy(), q_plan[k].copy())
    for part, name_ in zip(range(3), ("q_d", "qd_d", "qdd_d")):
        stepwise = np.concatenate([r[part] for r in rows])
        assert np.array_equal(whole[part], stepwise), name_
    jac = model.fingertip_jacobians(whole[0][-1])  # (N, 3, nv): the answer's gradient is 0
    miss = (x_d[-1] - model.fingertip_positions(whole[0][-1])).reshape(-1)
    assert np.abs(jac.reshape(3 * n, -1).T @ miss).max() < 1e-12
