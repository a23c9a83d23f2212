"""The closed-loop simulator against independent truths.

* closed forms of the linear error dynamics of eq. (35) (perfect model:
  e'' + kv e' + kp e = 0), and the first-order convergence of semi-implicit Euler;
* conservation of energy by the uncontrolled plant (T from CRBA/Pinocchio's
  kinetic energy, V from the potential energy), and a tight-tolerance Runge-Kutta
  reference that conserves it to 1e-8;
* the contact laws re-applied to the recorded tip positions;
* static equilibria solved independently (scipy) from M, G, J and the law;
* the Gaussian statistics of the injected noise;
* scaling laws of the mismatched model; a linear recursion that predicts the
  divergence step.

Measured numbers (printed with ``pytest -s``) are collected in the report of
the test run; see the docstrings for what each one means.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from multifinger import HandModel, preset
from multifinger.contact import LinearSpring, SpringDamper
from multifinger.control import (
    NO_IMPEDANCE,
    PAPER_IMPEDANCE_GAINS,
    HandController,
    JointPDGains,
)
from multifinger.exceptions import SimulationDivergedError, SpecError, SpecFileError
from multifinger.metrics import contact_speed, contact_time
from multifinger.simulation import (
    ForceNoise,
    SimulationResult,
    Simulator,
    mismatched_model,
    scaled_spec,
    simulate,
)
from multifinger.trajectory import Sine, Step, tip_step

KP, KV, WN = 100.0, 20.0, 10.0  # the paper's joint gains, omega_n = 10 rad/s

# The paper's Test 2 (Section 4) [m].
START = np.array([0.135, 0.100, -0.025])
TARGET = np.array([0.115, 0.1537, -0.025])
OBJ = np.array([0.118, 0.1527, -0.025])
K_OBJECT = 50.0  # [N/m]
NORMAL = (TARGET - OBJ) / np.linalg.norm(TARGET - OBJ)


class ZeroTorque(HandController):
    """No control at all: the plant moves freely (for energy checks)."""

    def torque_kernel(self, *args: object, **kwargs: object):  # type: ignore[override]
        def kernel(reference: np.ndarray, out: np.ndarray) -> np.ndarray:
            out[:] = 0.0
            return out

        return kernel


def hold(q: np.ndarray) -> Step:
    return Step(tuple(q), tuple(q))


def kinetic(model: HandModel, res: SimulationResult) -> np.ndarray:
    return np.array([model.kinetic_energy(q, v) for q, v in zip(res.q, res.v)])


def potential(model: HandModel, res: SimulationResult) -> np.ndarray:
    return np.array([model.potential_energy(q) for q in res.q])


# ---------------------------------------------------------------- eq. (35) closed forms
E0 = math.radians(20.0)


def step_run(model: HandModel, dt: float, duration: float = 2.0) -> SimulationResult:
    n = model.nq
    return simulate(
        model, HandController(model), Step((0.0,) * n, (E0,) * n), duration, q0=np.zeros(n), dt=dt
    )


def test_step_error_is_critically_damped_closed_form(paper_model: HandModel) -> None:
    """20 deg step on all joints, gravity on: e(t) = e0 (1 + wn t) exp(-wn t)."""
    assert np.linalg.norm(paper_model.gravity_torques(np.zeros(6))) > 1e-3  # gravity acts
    errors = {}
    for dt in (1e-3, 5e-4):
        res = step_run(paper_model, dt)
        exact = E0 * (1.0 + WN * res.t) * np.exp(-WN * res.t)
        errors[dt] = float(np.max(np.abs(res.joint_error - exact[:, None])))
    # integration accuracy: ~0.3 % of the step at dt = 1 ms
    assert errors[1e-3] < 2e-3
    order = errors[1e-3] / errors[5e-4]
    print(
        f"\nstep closed form: max err {errors[1e-3]:.3e} rad (dt=1ms), "
        f"{errors[5e-4]:.3e} rad (dt=0.5ms), ratio {order:.3f}"
    )
    assert 1.6 < order < 2.6  # semi-implicit Euler is first order


@pytest.mark.parametrize("name", ["paper", "five"])
def test_step_error_is_exactly_the_discrete_linear_recursion(name: str) -> None:
    """Perfect model: each step's acceleration is the commanded one, so the sampled
    error obeys semi-implicit Euler of e'' + kv e' + kp e = 0 to round-off."""
    model = HandModel.from_spec(preset(name))
    h = 1e-3
    res = step_run(model, h, 1.0)
    e, e_dot = E0, 0.0
    rec = np.empty(res.n_samples)
    for k in range(res.n_samples):
        rec[k] = e
        e_dot += h * (-KP * e - KV * e_dot)
        e += h * e_dot
    assert np.max(np.abs(res.joint_error - rec[:, None])) < 1e-9
    assert np.allclose(-res.v, np.gradient(rec, h)[:, None], atol=0.05)  # sanity of v


def test_sine_tracking_error_closed_form(paper_model: HandModel) -> None:
    """q_d = 0.2 sin(pi t) from rest at q = 0: e(0) = 0, e'(0) = 0.2 pi and
    e'' + 20 e' + 100 e = 0 (eq. 35) give e(t) = 0.2 pi t exp(-10 t)."""
    n = paper_model.nq
    errors = {}
    for dt in (1e-3, 5e-4):
        res = simulate(
            paper_model,
            HandController(paper_model),
            Sine.uniform(n, 0.2, math.pi),
            2.0,
            q0=np.zeros(n),
            dt=dt,
        )
        exact = 0.2 * math.pi * res.t * np.exp(-10.0 * res.t)
        errors[dt] = float(np.max(np.abs(res.joint_error - exact[:, None])))
    peak = 0.2 * math.pi / (10.0 * math.e)  # 23.1 mrad at t = 0.1 s
    assert errors[1e-3] < 0.03 * peak
    assert 1.6 < errors[1e-3] / errors[5e-4] < 2.6


# ---------------------------------------------------------------- energy of the bare plant
def energy_drift(
    model: HandModel, q0: np.ndarray, v0: np.ndarray, dt: float, duration: float
) -> tuple[np.ndarray, np.ndarray, SimulationResult]:
    res = simulate(model, ZeroTorque(model), hold(q0), duration, q0=q0, v0=v0, dt=dt)
    kin = kinetic(model, res)
    total = kin + potential(model, res)
    return np.abs(total - total[0]) / kin.max(), kin, res


def test_free_motion_conserves_kinetic_energy() -> None:
    """No gravity, no torque: T is constant.

    Measured at dt = 1 ms (T0 ~ 0.36 mJ, speeds up to 8 rad/s): max |T - T0| / T0 ~ 0.07 %
    over [0, 1] s and ~0.18 % over [1, 2] s. The error is O(dt) (halves with dt) but it
    is a slow secular drift, not a bounded oscillation: the velocity update
    v += dt * aba(q, v) is explicit in v, so with a configuration-dependent M(q) the
    scheme is not symplectic.
    """
    model = HandModel.from_spec(preset("paper"), gravity=0.0)
    rng = np.random.default_rng(1)
    q0, v0 = rng.uniform(-1.0, 1.0, model.nq), rng.uniform(-2.0, 2.0, model.nq)
    drift = {}
    for dt in (1e-3, 5e-4):
        d, kin, res = energy_drift(model, q0, v0, dt, 2.0)
        assert kin[0] == pytest.approx(0.5 * v0 @ model.mass_matrix(q0) @ v0, rel=1e-12)
        assert np.max(np.abs(res.v)) > 3.0  # the motion is not trivial
        half = res.n_samples // 2
        drift[dt] = (float(d[:half].max()), float(d[half:].max()))
    first, second = drift[1e-3]
    print(
        f"\nfree-motion energy drift (dt=1ms): {first:.3%} over [0,1] s, "
        f"{second:.3%} over [1,2] s; dt=0.5ms: {drift[5e-4][1]:.3%} over [1,2] s"
    )
    assert second < 0.01  # < 1 % over 2 s at dt = 1 ms
    assert second < 4.0 * first  # grows at most ~linearly, no blow-up
    assert 1.6 < second / drift[5e-4][1] < 2.6  # the drift is integration error, O(dt)


def test_plant_dynamics_conserve_energy_exactly() -> None:
    """The same plant integrated by a tight Runge-Kutta (DOP853) keeps T + V to 1e-8:
    the drift above is the fixed-step integrator's, not the model's."""
    model = HandModel.from_spec(preset("paper"))
    n = model.nq
    rng = np.random.default_rng(1)
    q0, v0 = rng.uniform(-1.0, 1.0, n), rng.uniform(-2.0, 2.0, n)
    zero = np.zeros(n)

    def f(_t: float, y: np.ndarray) -> np.ndarray:
        return np.concatenate([y[n:], pin.aba(model.model, model.data, y[:n], y[n:], zero)])

    sol = solve_ivp(
        f, (0.0, 1.0), np.concatenate([q0, v0]), method="DOP853", rtol=1e-10, atol=1e-12
    )
    energy = [model.kinetic_energy(y[:n], y[n:]) + model.potential_energy(y[:n]) for y in sol.y.T]
    kin = max(model.kinetic_energy(y[:n], y[n:]) for y in sol.y.T)
    assert np.ptp(energy) / kin < 1e-8


def test_gravity_without_control_conserves_total_energy() -> None:
    """Gravity on, zero torque, swinging about the hanging pose: T + V is conserved
    to the same order (measured 0.75 % of max T at dt = 1 ms, 0.37 % at 0.5 ms)."""
    model = HandModel.from_spec(preset("paper"))
    hang = np.array([-math.pi / 2, 0.0, 0.0] * 2)
    assert np.allclose(model.gravity_torques(hang), 0.0, atol=1e-15)  # an equilibrium
    rng = np.random.default_rng(2)
    q0 = hang + rng.uniform(-0.2, 0.2, model.nq)
    v0 = rng.uniform(-0.5, 0.5, model.nq)
    drift = {}
    for dt in (1e-3, 5e-4):
        d, kin, _ = energy_drift(model, q0, v0, dt, 2.0)
        drift[dt] = float(d.max())
        # energy really is exchanged between T and V
        assert kin.min() < 0.2 * kin.max()
    print(
        f"\ngravity energy drift: {drift[1e-3]:.3%} (dt=1ms), {drift[5e-4]:.3%} (dt=0.5ms) of max T"
    )
    assert drift[1e-3] < 0.03
    assert 1.6 < drift[1e-3] / drift[5e-4] < 2.6


# ---------------------------------------------------------------- recorded contact forces
def test_recorded_spring_force_is_the_law_on_the_recorded_tips(paper_model: HandModel) -> None:
    n = paper_model.nq
    ref = tip_step(paper_model, {0: TARGET}, np.zeros(n))
    res = simulate(
        paper_model,
        HandController(paper_model),
        ref,
        1.0,
        LinearSpring(K_OBJECT, [tuple(OBJ), None]),
        q0=np.zeros(n),
    )
    for k in (0, 1, 17, 500, res.n_samples - 1):
        assert np.allclose(
            res.tip_positions[k], paper_model.fingertip_positions(res.q[k]), atol=1e-15
        )
        assert np.allclose(
            res.tip_velocities[k], paper_model.fingertip_velocities(res.q[k], res.v[k]), atol=1e-14
        )
    expected = K_OBJECT * (res.tip_positions[:, 0] - OBJ)
    assert np.allclose(res.contact_force[:, 0], expected, rtol=1e-13, atol=1e-16)
    assert np.array_equal(res.contact_force[:, 1], np.zeros((res.n_samples, 3)))
    assert np.array_equal(res.measured_force, res.contact_force)
    assert np.allclose(res.tip_positions[0, 0], START, atol=1e-12)


def test_recorded_spring_damper_force(paper_model: HandModel) -> None:
    """Unilateral law re-applied with the penetration computed here."""
    n = paper_model.nq
    center, radius, k, d = OBJ + 0.01 * NORMAL, 0.01, 200.0, 2.0
    contact = SpringDamper(k, d, tuple(center), radius, 0.0, paper_model.n_fingers)
    ref = tip_step(paper_model, {0: TARGET}, np.zeros(n))
    res = simulate(paper_model, HandController(paper_model), ref, 1.0, contact, q0=np.zeros(n))
    x, xdot = res.tip_positions[:, 0], res.tip_velocities[:, 0]
    rel = x - center
    dist = np.linalg.norm(rel, axis=1)
    normal = rel / dist[:, None]
    delta = radius - dist
    lam = np.where(delta > 0, np.maximum(k * delta - d * np.sum(xdot * normal, axis=1), 0.0), 0.0)
    assert np.allclose(res.contact_force[:, 0], -lam[:, None] * normal, rtol=1e-12, atol=1e-15)
    assert np.any(lam > 0) and np.any(lam == 0)  # the run has free and contact phases


# ---------------------------------------------------------------- the paper's Test 2
def run_test2(model: HandModel, gains, contact, duration: float = 3.0, **opts) -> SimulationResult:
    n = model.nq
    ctrl = HandController(model, impedance_gains=gains, contact_stiffness=K_OBJECT)
    ref = tip_step(model, {0: TARGET}, np.zeros(n))
    return simulate(model, ctrl, ref, duration, contact, q0=np.zeros(n), **opts)


def impact(res: SimulationResult) -> tuple[float, float]:
    x, xd = res.tip_positions[:, 0], res.tip_velocities[:, 0]
    return contact_time(res.t, x, OBJ, TARGET), contact_speed(res.t, x, xd, OBJ, TARGET)


def test_test2_without_impedance_reaches_target(paper_model: HandModel) -> None:
    spring = LinearSpring(K_OBJECT, [tuple(OBJ), None])
    res = run_test2(paper_model, NO_IMPEDANCE, spring)
    assert np.linalg.norm(res.tip_positions[0, 0] - START) < 1e-12
    assert np.linalg.norm(res.tip_positions[-1, 0] - TARGET) < 1e-4  # < 0.1 mm
    # eq. (34)'s J^T F cancels the spring, so the tip rests on the target and the
    # spring holds k (target - obj) = 50 N/m * 3.16 mm = 0.158 N.
    assert np.allclose(res.contact_force[-1, 0], K_OBJECT * (TARGET - OBJ), atol=1e-6)
    t_c, v_c = impact(res)
    assert 0.0 < t_c < 1.0 and v_c > 0.0


def test_test2_paper_impedance_settles_at_the_static_equilibrium(paper_model: HandModel) -> None:
    """The bilateral spring of eqs (10)-(12) with the paper's gains.

    At rest the plant needs tau = G + J^T F and the controller gives
    tau = M kp (q_d - q) + G + J^T (c F + K'_P (X_D - X)), c = 1 - K'_P K_F1 - K'_V K_F2,
    so M kp (q_d - q) - J^T ((K'_P K_F1 + K'_V K_F2) F + K'_P (X - X_D)) = 0 with
    F = k (X - X_obj). Solved here by scipy from q_d, independently of the simulator.
    The impedance term yields to the spring and parks the tip ~0.1 mm from the
    object point (force ~6 mN instead of 0.158 N).
    """
    g, m = PAPER_IMPEDANCE_GAINS, paper_model
    spring = LinearSpring(K_OBJECT, [tuple(OBJ), None])
    res = run_test2(m, g, spring)
    q_d = res.q_ref[-1]
    x_d = m.fingertip_positions(q_d)

    def residual(q: np.ndarray) -> np.ndarray:
        x = m.fingertip_positions(q)
        f = np.zeros_like(x)
        f[0] = K_OBJECT * (x[0] - OBJ)
        w = (g.kp * g.kf1 + g.kv * g.kf2) * f + g.kp * (x - x_d)
        return m.mass_matrix(q) @ (KP * (q_d - q)) - m.fingertip_jacobian(q).T @ w.reshape(-1)

    q_eq = fsolve(residual, q_d, xtol=1e-13)
    assert np.max(np.abs(residual(q_eq))) < 1e-12
    assert np.max(np.abs(res.v[-1])) < 1e-8  # at rest after 3 s
    assert np.allclose(res.q[-1], q_eq, atol=1e-9)
    tip = m.fingertip_positions(q_eq)[0]
    assert np.linalg.norm(tip - OBJ) < 2e-4
    assert np.linalg.norm(res.contact_force[-1, 0]) < 0.1 * K_OBJECT * np.linalg.norm(TARGET - OBJ)

    free = run_test2(m, NO_IMPEDANCE, spring)
    (t_imp, v_imp), (t_free, v_free) = impact(res), impact(free)
    # Measured: with the bilateral spring the impedance loop meets the plane *earlier and
    # faster* (t 0.027 s vs 0.444 s, 0.62 m/s vs 0.030 m/s): before contact F = k (X - X_obj)
    # is large and -K'_P K_F1 F - K'_V K_F2 F pulls the tip towards the object.
    print(
        f"\nTest 2 bilateral spring: contact t {t_imp:.4f} s vs {t_free:.4f} s, speed "
        f"{v_imp:.4f} vs {v_free:.4f} m/s, ratio {v_imp / v_free:.2f}"
    )


def test_test2_unilateral_contact_impedance_meets_object_slowly(paper_model: HandModel) -> None:
    """With a contact that exerts no force before touching (a sphere whose surface
    passes through the object point with the Test-2 normal), the paper's impedance
    gains make the fingertip meet the object far more slowly and later.

    Measured: speed ratio 0.158 (4.8 mm/s vs 30 mm/s), contact at 2.10 s vs 0.44 s.
    """
    radius = 0.01
    sphere = SpringDamper(
        K_OBJECT, 0.0, tuple(OBJ + radius * NORMAL), radius, 0.0, paper_model.n_fingers
    )
    free = run_test2(paper_model, NO_IMPEDANCE, sphere)
    imp = run_test2(paper_model, PAPER_IMPEDANCE_GAINS, sphere)
    (t_free, v_free), (t_imp, v_imp) = impact(free), impact(imp)
    print(
        f"\nTest 2 unilateral: contact t {t_imp:.4f} s vs {t_free:.4f} s, speed "
        f"{v_imp:.4f} vs {v_free:.4f} m/s, ratio {v_imp / v_free:.3f}"
    )
    assert math.isfinite(t_imp) and math.isfinite(t_free)
    assert v_imp < 0.3 * v_free
    assert t_imp > t_free + 1.0
    # without impedance the tip still reaches the target, 3.16 mm inside the sphere
    assert np.linalg.norm(free.tip_positions[-1, 0] - TARGET) < 1e-4


# ---------------------------------------------------------------- noise
def test_force_noise_reproducible_and_calibrated(paper_model: HandModel) -> None:
    spring = LinearSpring(K_OBJECT, [tuple(OBJ), None])
    clean = run_test2(paper_model, NO_IMPEDANCE, spring)
    power = ForceNoise.signal_power_of(clean.contact_force[:, 0])
    assert power == pytest.approx(np.mean(clean.contact_force[:, 0] ** 2))
    snr = 20.0
    runs = [
        run_test2(paper_model, NO_IMPEDANCE, spring, noise=ForceNoise(snr, power, seed=s))
        for s in (7, 7, 8)
    ]
    assert runs[0] == runs[1]
    assert runs[0] != runs[2]
    assert not np.array_equal(runs[0].measured_force, runs[2].measured_force)
    assert runs[0] != clean
    sigma = math.sqrt(power / 10.0 ** (snr / 10.0))
    for res in runs[::2]:
        noise = res.measured_force - res.contact_force
        # 3 * 3001 * 2 i.i.d. samples: the std estimate is good to ~0.5 %
        assert np.std(noise) == pytest.approx(sigma, rel=0.05)
        assert abs(np.mean(noise)) < 4.0 * sigma / math.sqrt(noise.size)
        # the true force is still the law on the (now perturbed) tip positions
        assert np.allclose(
            res.contact_force[:, 0],
            K_OBJECT * (res.tip_positions[:, 0] - OBJ),
            rtol=1e-13,
            atol=1e-16,
        )


def test_force_noise_validation() -> None:
    with pytest.raises(SpecError):
        ForceNoise(20.0, 0.0)
    with pytest.raises(SpecError):
        ForceNoise(20.0, 1.0, seed=-1)
    assert ForceNoise(10.0, 2.0).variance == pytest.approx(0.2)


# ---------------------------------------------------------------- model mismatch
def test_mismatched_model_scales_masses_and_lengths(paper_model: HandModel) -> None:
    spec = preset("paper")
    fm, fl = 0.1, 0.1
    wrong = mismatched_model(paper_model, fm, fl)
    moving = sum(p.mass for f in spec.fingers for p in f.phalanges)
    total = sum(wrong.model.inertias[j].mass for j in range(1, wrong.model.njoints))
    assert total == pytest.approx((1 + fm) * moving, rel=1e-12)
    # finger 1 stretched along +x from its base (35, 100, -25) mm: 100 mm -> 110 mm
    tips0 = wrong.fingertip_positions(np.zeros(wrong.nq))
    assert np.allclose(tips0[0], [0.035 + 0.110, 0.100, -0.025], atol=1e-12)
    assert np.allclose(tips0[1], [-0.035 - 0.110, 0.100, -0.025], atol=1e-12)
    assert wrong.gravity == paper_model.gravity
    assert np.array_equal(wrong.gravity_vector, paper_model.gravity_vector)
    # scaling laws of a chain scaled by (m, L): M ~ m L^2, G ~ m L, tip - base ~ L
    rng = np.random.default_rng(5)
    for _ in range(3):
        q = rng.uniform(-1.5, 1.5, paper_model.nq)
        assert np.allclose(
            wrong.mass_matrix(q), 1.1**3 * paper_model.mass_matrix(q), rtol=1e-12, atol=1e-18
        )
        assert np.allclose(
            wrong.gravity_torques(q),
            1.1**2 * paper_model.gravity_torques(q),
            rtol=1e-12,
            atol=1e-18,
        )
        base = np.array([f.base_position for f in spec.fingers])
        assert np.allclose(
            wrong.fingertip_positions(q) - base,
            1.1 * (paper_model.fingertip_positions(q) - base),
            atol=1e-14,
        )
    scaled = scaled_spec(spec, fm, fl)
    assert scaled.fingers[0].phalanges[0].length == pytest.approx(0.055)
    assert scaled.fingers[0].phalanges[2].mass == pytest.approx(0.0132)
    assert scaled.palm == spec.palm
    with pytest.raises(SpecError):
        mismatched_model(paper_model, -1.0)


def test_mismatch_run_converges_to_the_predicted_offset(paper_model: HandModel) -> None:
    """10 % mass and length error in the controller's model (joint goal from the true IK).

    The run still converges (to rest), but to where the PD balances the gravity error:
    M^(q) kp (q_d - q) + G^(q) = G(q) (perfect-model terms cancel at rest). Measured:
    the tip ends 10.9 mm from the target (errors up to 0.51 rad): the computed-torque PD
    acts through M^ (~1e-4 kg m^2) so its joint stiffness kp M^ is small next to G.
    """
    m = paper_model
    wrong = mismatched_model(m, 0.1, 0.1)
    n = m.nq
    ref = tip_step(m, {0: TARGET}, np.zeros(n))
    res = simulate(m, HandController(wrong), ref, 3.0, q0=np.zeros(n))
    qf = res.q[-1]
    e_pred = np.linalg.solve(
        KP * wrong.mass_matrix(qf), m.gravity_torques(qf) - wrong.gravity_torques(qf)
    )
    assert np.max(np.abs(res.v[-1])) < 1e-6
    assert np.allclose(res.joint_error[-1], e_pred, atol=1e-8)
    miss = np.linalg.norm(res.tip_positions[-1, 0] - TARGET)
    print(
        f"\n10 % mismatch: final tip error {miss * 1e3:.2f} mm, "
        f"max joint error {np.max(np.abs(res.joint_error[-1])):.3f} rad"
    )
    assert miss < 0.02  # near the target: within 20 mm of a 57 mm move
    # the same hand with a perfect model reaches the target
    exact = simulate(m, HandController(m), ref, 3.0, q0=np.zeros(n))
    assert np.linalg.norm(exact.tip_positions[-1, 0] - TARGET) < 1e-6


# ---------------------------------------------------------------- divergence
def test_divergence_step_matches_linear_recursion(paper_model: HandModel) -> None:
    """dt = 0.05 s with kp = 1e6: kp dt^2 = 2500 > 4, semi-implicit Euler is unstable.

    With a perfect model the joint error follows the linear recursion exactly, which
    predicts the first step whose speed exceeds the 1000 rad/s limit.
    """
    n, dt, kp, kv, e0 = paper_model.nq, 0.05, 1e6, 2e3, 1e-9
    ctrl = HandController(paper_model, JointPDGains(kp=kp, kv=kv))
    sim = Simulator(paper_model, ctrl, Step((0.0,) * n, (e0,) * n), dt=dt)
    e, e_dot, first_bad = e0, 0.0, None
    for k in range(100):
        if abs(e_dot) >= 1e3:
            first_bad = k
            break
        e_dot += dt * (-kp * e - kv * e_dot)
        e += dt * e_dot
    assert first_bad is not None and first_bad > 2
    with pytest.raises(SimulationDivergedError) as info:
        sim.run(1.0, q0=np.zeros(n))
    err = info.value
    assert err.step == first_bad
    assert err.time == pytest.approx(first_bad * dt)
    msg = str(err)
    assert f"step {first_bad}" in msg
    assert "smaller time step" in msg


def test_stiff_contact_diverges_with_a_clear_error(paper_model: HandModel) -> None:
    """k = 1e9 N/m without the J^T F feed-forward: dt * sqrt(k / m_tip) >> 2."""
    n = paper_model.nq
    anchor = START + np.array([0.0, 0.001, 0.0])
    spring = LinearSpring(1e9, [tuple(anchor), None])
    ctrl = HandController(paper_model, compensate_contact=False)
    with pytest.raises(SimulationDivergedError) as info:
        simulate(paper_model, ctrl, hold(np.zeros(n)), 1.0, spring, q0=np.zeros(n))
    err = info.value
    assert 0 < err.step < 100
    assert f"step {err.step}" in str(err)
    assert "softer contact stiffness" in str(err)


# ---------------------------------------------------------------- SimulationResult files
@pytest.fixture(scope="module")
def short_result() -> SimulationResult:
    model = HandModel.from_spec(preset("paper"))
    spring = LinearSpring(K_OBJECT, [tuple(OBJ), None])
    return run_test2(
        model, PAPER_IMPEDANCE_GAINS, spring, duration=0.1, noise=ForceNoise(30.0, 1e-2, seed=1)
    )


def test_npz_round_trip(short_result: SimulationResult, tmp_path) -> None:
    path = short_result.save_npz(tmp_path / "run.npz")
    back = SimulationResult.load_npz(path)
    assert back == short_result
    assert back.joint_names == short_result.joint_names
    assert back.metadata == {"dt": 1e-3, "substeps": 1, "duration": 0.1}


def test_csv_layout(short_result: SimulationResult, tmp_path) -> None:
    r = short_result
    path = r.save_csv(tmp_path / "run.csv")
    with path.open(newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    assert header[:3] == ["t", "q_f1_mcp", "q_f1_pip"]
    assert len(header) == 1 + 5 * 6 + 6 * 3 * 2
    assert len(body) == r.n_samples == 101
    table = np.array(body, dtype=float)
    assert np.array_equal(table[:, 0], r.t)
    assert np.array_equal(table[:, header.index("q_f2_dip")], r.q[:, 5])
    assert np.array_equal(table[:, header.index("tau_f1_mcp")], r.tau[:, 0])
    assert np.array_equal(table[:, header.index("f1_tip_f_y")], r.contact_force[:, 0, 1])
    assert np.array_equal(table[:, header.index("f2_tip_fmeas_z")], r.measured_force[:, 1, 2])


def test_load_npz_rejects_missing_and_garbage_files(tmp_path) -> None:
    with pytest.raises(SpecFileError, match="no such file"):
        SimulationResult.load_npz(tmp_path / "missing.npz")
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"this is not a zip archive\x00\x01")
    with pytest.raises(SpecFileError):
        SimulationResult.load_npz(garbage)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.arange(3))
    with pytest.raises(SpecFileError, match="not a multifinger result"):
        SimulationResult.load_npz(other)


# ---------------------------------------------------------------- any number of fingers
@pytest.mark.parametrize("name", ["three", "five"])
def test_all_fingers_tip_step_converges(name: str) -> None:
    model = HandModel.from_spec(preset(name))
    n = model.nq
    q_flex = np.tile([0.3, 0.5, 0.0], model.n_fingers)
    targets = model.fingertip_positions(q_flex)  # inward: every finger flexed
    ref = tip_step(model, dict(enumerate(targets)), np.zeros(n))
    res = simulate(model, HandController(model), ref, 2.0, q0=np.zeros(n))
    start = np.linalg.norm(res.tip_positions[0] - targets, axis=1)
    final = np.linalg.norm(res.tip_positions[-1] - targets, axis=1)
    assert np.all(start > 0.03)
    assert np.all(final < 5e-4)
    assert res.tip_positions.shape == (2001, model.n_fingers, 3)


def test_simulator_rejects_mismatched_parts(paper_model: HandModel) -> None:
    three = HandModel.from_spec(preset("three"))
    n = paper_model.nq
    with pytest.raises(SpecError, match="reference"):
        Simulator(paper_model, HandController(paper_model), hold(np.zeros(9)))
    with pytest.raises(SpecError, match="controller"):
        Simulator(paper_model, HandController(three), hold(np.zeros(n)))
    with pytest.raises(SpecError, match="contact"):
        Simulator(
            paper_model,
            HandController(paper_model),
            hold(np.zeros(n)),
            LinearSpring(K_OBJECT, [tuple(OBJ)]),
        )
