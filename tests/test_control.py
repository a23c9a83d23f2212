"""Controllers (eq. 34, eqs 54-56) against independent truths.

* the control law assembled by hand from M(q), C(q, v), G(q), J(q), X(q), Xdot(q, v)
  (CRBA, Christoffel Coriolis matrix, generalized gravity: other Pinocchio
  algorithms than the controller's RNEA) for every preset;
* for the paper hand, the same law built from the paper's closed-form model
  (corrected Appendix A, eqs 2, 3, 7, 8: numpy, no Pinocchio);
* the gain rules of Section 3.1 and eq. (74).
"""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest

from conftest import random_state
from multifinger import reference as ref
from multifinger.control import (
    NO_IMPEDANCE,
    PAPER_IMPEDANCE_GAINS,
    PAPER_JOINT_GAINS,
    ComputedTorque,
    HandController,
    Impedance,
    ImpedanceGains,
    JointPDGains,
    check_impedance_gains,
    check_joint_gains,
)
from multifinger.exceptions import SpecError, UnstableGainsError
from multifinger.model import HandModel

# Impedance gains with every term distinct and non-zero, so a swapped or dropped
# term shows up.
ODD_GAINS = ImpedanceGains(kf1=0.37, kf2=0.11, kp=2.3, kv=0.7)


def random_reference(model: HandModel, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """A random desired state, task reference and measured force."""
    n, nf = model.nq, model.n_fingers
    return {
        "q_d": rng.uniform(-1.0, 1.0, n),
        "v_d": rng.uniform(-2.0, 2.0, n),
        "a_d": rng.uniform(-5.0, 5.0, n),
        "x_d": rng.uniform(-0.2, 0.2, (nf, 3)),
        "xdot_d": rng.uniform(-0.5, 0.5, (nf, 3)),
        "force": rng.uniform(-3.0, 3.0, (nf, 3)),
    }


def hand_formula(
    model: HandModel,
    joint: JointPDGains,
    imp: ImpedanceGains,
    q: np.ndarray,
    v: np.ndarray,
    r: dict[str, np.ndarray],
    *,
    compensate_contact: bool = True,
) -> np.ndarray:
    r"""eq. (34) + eq. (56), written out term by term.

    M(a_d + kv(v_d - v) + kp(q_d - q)) + C v + G + J^T F
      + J^T (K'_P (X_D - X - K_F1 F) + K'_V (Xdot_D - Xdot - K_F2 F)).
    """
    m = model.mass_matrix(q)
    c = model.coriolis_matrix(q, v)
    g = model.gravity_torques(q)
    jac = model.fingertip_jacobian(q)
    x = model.fingertip_positions(q)
    xdot = model.fingertip_velocities(q, v)
    f = r["force"]
    a = r["a_d"] + joint.kv * (r["v_d"] - v) + joint.kp * (r["q_d"] - q)
    tau = m @ a + c @ v + g
    if compensate_contact:
        tau = tau + jac.T @ f.reshape(-1)
    dx = r["x_d"] - x - imp.kf1 * f
    dxdot = r["xdot_d"] - xdot - imp.kf2 * f
    return tau + jac.T @ (imp.kp * dx + imp.kv * dxdot).reshape(-1)


def closed_form_formula(
    joint: JointPDGains,
    imp: ImpedanceGains,
    q: np.ndarray,
    v: np.ndarray,
    r: dict[str, np.ndarray],
) -> np.ndarray:
    """The same law for the paper hand from the closed-form model only (no Pinocchio)."""
    p = ref.PAPER_FINGER
    tau = np.empty(6)
    for finger in (1, 2):
        s = slice(3 * (finger - 1), 3 * finger)
        qi, vi = q[s], v[s]
        a = r["a_d"][s] + joint.kv * (r["v_d"][s] - vi) + joint.kp * (r["q_d"][s] - qi)
        jac = ref.fingertip_jacobian(qi, finger, p)
        x = ref.fingertip_transform(qi, finger, p)[:3, 3]
        xdot = jac @ vi
        f = r["force"][finger - 1]
        w = (
            f
            + imp.kp * (r["x_d"][finger - 1] - x - imp.kf1 * f)
            + imp.kv * (r["xdot_d"][finger - 1] - xdot - imp.kf2 * f)
        )
        # Gravity (0, -g) in the hand frame is (0, -g) in both finger planes
        # (finger 2 is turned by pi about the vertical y axis).
        tau[s] = (
            ref.mass_matrix(p, qi) @ a
            + ref.coriolis_vector(p, qi, vi)
            + ref.gravity_vector(p, qi)
            + jac.T @ w
        )
    return tau


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


# ---------------------------------------------------------------- joint gains (Section 3.1)
def test_from_time_constant_gives_the_papers_gains() -> None:
    g = JointPDGains.from_time_constant(0.1, 1.0)
    assert (g.kp, g.kv) == (100.0, 20.0)
    assert g == PAPER_JOINT_GAINS
    assert g.natural_frequency == pytest.approx(10.0)
    assert g.damping_ratio == pytest.approx(1.0)
    # Another point of omega_n = 1/T, kv = 2 zeta omega_n: T = 0.05 s, zeta = 0.5.
    h = JointPDGains.from_time_constant(0.05, 0.5)
    assert h.kp == pytest.approx(400.0) and h.kv == pytest.approx(20.0)


@pytest.mark.parametrize(
    "kp, kv, bad", [(0.0, 20.0, "kp"), (-1.0, 20.0, "kp"), (100.0, 0.0, "kv"), (100.0, -3.0, "kv")]
)
def test_joint_gains_reject_non_positive(kp: float, kv: float, bad: str) -> None:
    with pytest.raises(SpecError) as info:
        JointPDGains(kp=kp, kv=kv)
    assert info.value.field == bad
    assert bad in str(info.value) and "Section 3.1" in str(info.value)


def test_from_time_constant_rejects_bad_arguments() -> None:
    with pytest.raises(SpecError, match="time_constant"):
        JointPDGains.from_time_constant(0.0)
    with pytest.raises(SpecError, match="damping_ratio"):
        JointPDGains.from_time_constant(0.1, -1.0)


def test_check_joint_gains_catches_gains_built_around_validation() -> None:
    g = JointPDGains(100.0, 20.0)
    object.__setattr__(g, "kv", 0.0)  # bypasses __post_init__
    with pytest.raises(UnstableGainsError) as info:
        check_joint_gains(g)
    assert info.value.gain == "kv" and "Section 3.1" in str(info.value)


# ---------------------------------------------------------------- impedance gains (eq. 74)
@pytest.mark.parametrize("name", ["kf1", "kf2", "kp", "kv"])
def test_impedance_gains_reject_negative(name: str) -> None:
    values = {"kf1": 1.0, "kf2": 1.0, "kp": 1.0, "kv": 1.0, name: -0.1}
    with pytest.raises(SpecError) as info:
        ImpedanceGains(**values)
    assert info.value.field == name


def test_impedance_enabled() -> None:
    assert not NO_IMPEDANCE.enabled
    assert PAPER_IMPEDANCE_GAINS.enabled
    for name in ("kf1", "kf2", "kp", "kv"):
        assert dataclasses.replace(NO_IMPEDANCE, **{name: 0.5}).enabled


def test_paper_impedance_gains() -> None:
    assert PAPER_IMPEDANCE_GAINS.as_dict() == {"kf1": 1.8089, "kf2": 1.0, "kp": 1.0, "kv": 1.0}


def test_eq74_kv_zero_with_loop_on_is_unstable(paper_model: HandModel) -> None:
    gains = ImpedanceGains(kf1=1.8089, kf2=1.0, kp=1.0, kv=0.0)
    for build in (
        lambda: check_impedance_gains(gains, 50.0),
        lambda: Impedance(gains, 50.0),
        lambda: HandController(paper_model, impedance_gains=gains, contact_stiffness=50.0),
    ):
        with pytest.raises(UnstableGainsError) as info:
            build()
        assert info.value.gain == "kv"
        assert "kv" in str(info.value) and "eq. 74" in str(info.value)


def test_eq74_needs_a_restoring_stiffness() -> None:
    # K'_P = 0 and k_e = 0: 2K'_P + 2K'_P K_F1 k_e + 2K'_V K_F2 k_e + 2k_e = 0, not > 0.
    gains = ImpedanceGains(kf1=1.0, kf2=1.0, kp=0.0, kv=1.0)
    with pytest.raises(UnstableGainsError, match=r"eq\. 74"):
        check_impedance_gains(gains, 0.0)
    check_impedance_gains(gains, 50.0)  # k_e > 0 makes the bound positive


def test_all_zero_impedance_is_allowed(paper_model: HandModel) -> None:
    check_impedance_gains(NO_IMPEDANCE, 0.0)
    HandController(paper_model, impedance_gains=NO_IMPEDANCE)
    HandController(paper_model, impedance_gains=PAPER_IMPEDANCE_GAINS, contact_stiffness=50.0)


# ---------------------------------------------------------------- the control law
def _hot_path(
    ctrl: HandController, q: np.ndarray, v: np.ndarray, r: dict[str, np.ndarray]
) -> np.ndarray:
    """reference_terms() + torque_step(), fed with kinematics from the model's plain API.

    torque_step is the simulator's internal hot path; its arguments are matched by
    name (the stacked layouts are the ones its docstring gives).
    """
    reference = ctrl.reference_terms(
        r["q_d"][None], r["v_d"][None], r["a_d"][None], r["x_d"][None], r["xdot_d"][None]
    )
    model = ctrl.model
    x = model.fingertip_positions(q)
    xdot = model.fingertip_velocities(q, v)
    jac = model.fingertip_jacobian(q)
    f = r["force"]
    # The stacked state row [q; v; X; Xdot; F] that the docstring describes.
    row = np.concatenate([q, v, x.ravel(), xdot.ravel(), f.ravel()])
    known = {
        "row": row,
        "q": row[: model.nq],
        "v": row[model.nq : 2 * model.nq],
        "reference": reference[0],
        "jacobian_t": np.ascontiguousarray(jac.T),
        "out": None,
    }
    names = list(inspect.signature(ctrl.torque_step).parameters)
    missing = [n for n in names if n not in known]
    assert not missing, f"unknown torque_step arguments {missing}: update this test"
    return ctrl.torque_step(**{n: known[n] for n in names})


def _all_paths(
    ctrl: HandController, q: np.ndarray, v: np.ndarray, r: dict[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """torque() and the hot path for the same inputs."""
    plain = ctrl.torque(q, v, r["q_d"], r["v_d"], r["a_d"], r["x_d"], r["xdot_d"], r["force"])
    return plain, _hot_path(ctrl, q, v, r)


@pytest.mark.parametrize("gains", [ODD_GAINS, PAPER_IMPEDANCE_GAINS, NO_IMPEDANCE])
@pytest.mark.parametrize("compensate", [True, False])
def test_torque_equals_hand_assembled_law(
    preset_model: HandModel, rng: np.random.Generator, gains: ImpedanceGains, compensate: bool
) -> None:
    joint = JointPDGains(kp=37.0, kv=9.0)
    ctrl = HandController(
        preset_model, joint, gains, contact_stiffness=50.0, compensate_contact=compensate
    )
    for _ in range(5):
        q, v, _ = random_state(preset_model, rng)
        r = random_reference(preset_model, rng)
        expected = hand_formula(preset_model, joint, gains, q, v, r, compensate_contact=compensate)
        plain, hot = _all_paths(ctrl, q, v, r)
        assert rel_err(plain, expected) < 1e-10
        assert rel_err(hot, expected) < 1e-10
        assert rel_err(hot, plain) < 1e-12


@pytest.mark.parametrize("gains", [ODD_GAINS, PAPER_IMPEDANCE_GAINS])
def test_paper_hand_law_equals_closed_form_model(
    paper_model: HandModel, rng: np.random.Generator, gains: ImpedanceGains
) -> None:
    ctrl = HandController(paper_model, PAPER_JOINT_GAINS, gains, contact_stiffness=50.0)
    for _ in range(5):
        q, v, _ = random_state(paper_model, rng)
        r = random_reference(paper_model, rng)
        expected = closed_form_formula(PAPER_JOINT_GAINS, gains, q, v, r)
        plain, hot = _all_paths(ctrl, q, v, r)
        assert rel_err(plain, expected) < 1e-9
        assert rel_err(hot, expected) < 1e-9


def test_zero_impedance_is_pure_computed_torque(
    preset_model: HandModel, rng: np.random.Generator
) -> None:
    ctrl = HandController(preset_model)  # paper gains, impedance off
    ct = ComputedTorque(preset_model, PAPER_JOINT_GAINS)
    for _ in range(5):
        q, v, _ = random_state(preset_model, rng)
        r = random_reference(preset_model, rng)
        jac = preset_model.fingertip_jacobian(q)
        # eq. (34) alone: M a + C v + G + J^T F, with a = a_d + kv e_dot + kp e.
        a = r["a_d"] + 20.0 * (r["v_d"] - v) + 100.0 * (r["q_d"] - q)
        expected = (
            preset_model.mass_matrix(q) @ a
            + preset_model.coriolis_matrix(q, v) @ v
            + preset_model.gravity_torques(q)
            + jac.T @ r["force"].reshape(-1)
        )
        plain, hot = _all_paths(ctrl, q, v, r)
        assert rel_err(plain, expected) < 1e-10
        assert rel_err(hot, expected) < 1e-10
        direct = ct.torque(q, v, r["q_d"], r["v_d"], r["a_d"], jac, r["force"])
        assert rel_err(direct, expected) < 1e-10
        # With the loop off, the task reference cannot matter.
        r2 = dict(r, x_d=r["x_d"] + 1.0, xdot_d=-r["xdot_d"])
        assert np.allclose(_all_paths(ctrl, q, v, r2)[0], plain, rtol=0, atol=1e-15)


@pytest.mark.parametrize("gains", [NO_IMPEDANCE, ODD_GAINS])
def test_compensate_contact_false_drops_exactly_jt_f(
    preset_model: HandModel, rng: np.random.Generator, gains: ImpedanceGains
) -> None:
    on = HandController(preset_model, impedance_gains=gains, contact_stiffness=50.0)
    off = HandController(
        preset_model, impedance_gains=gains, contact_stiffness=50.0, compensate_contact=False
    )
    for _ in range(5):
        q, v, _ = random_state(preset_model, rng)
        r = random_reference(preset_model, rng)
        jtf = preset_model.fingertip_jacobian(q).T @ r["force"].reshape(-1)
        for path in (0, 1):
            diff = _all_paths(on, q, v, r)[path] - _all_paths(off, q, v, r)[path]
            assert rel_err(diff, jtf) < 1e-10
        # Without compensation and without impedance the force has no effect at all.
        if not gains.enabled:
            r0 = dict(r, force=np.zeros_like(r["force"]))
            assert np.allclose(
                _all_paths(off, q, v, r)[0], _all_paths(off, q, v, r0)[0], rtol=0, atol=1e-15
            )


def test_computed_torque_linearizes_the_plant(
    preset_model: HandModel, rng: np.random.Generator
) -> None:
    """eq. (35): with an exact model the plant's acceleration is the commanded one."""
    ctrl = HandController(preset_model)
    for _ in range(3):
        q, v, _ = random_state(preset_model, rng)
        r = random_reference(preset_model, rng)
        tau = ctrl.torque(q, v, r["q_d"], r["v_d"], r["a_d"], r["x_d"], r["xdot_d"], r["force"])
        jac = preset_model.fingertip_jacobian(q)
        # Plant: M qdd + C v + G = tau - J^T F  (eqs 15-16).
        qdd = preset_model.forward_dynamics(q, v, tau - jac.T @ r["force"].reshape(-1))
        e, e_dot, e_ddot = r["q_d"] - q, r["v_d"] - v, r["a_d"] - qdd
        assert np.allclose(e_ddot + 20.0 * e_dot + 100.0 * e, 0.0, atol=1e-7)
