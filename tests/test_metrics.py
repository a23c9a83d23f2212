"""Metrics of Test 1 (step response) and Test 2 (fingertip approach) against closed forms.

Time grids are dense (dt = 1e-4 s). The metrics interpolate linearly between
samples, so a crossing instant is off by at most ``dt² · max|y''| / (8 |y'|)``
(below 1e-7 s for the signals below); the tolerances sit about 10x above that bound.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from multifinger.exceptions import ArgumentError
from multifinger.metrics import (
    StepMetrics,
    contact_speed,
    contact_time,
    force_overshoot_pct,
    json_safe,
    max_abs_error,
    max_deviation,
    overshoot_pct,
    position_error_pct,
    rise_time,
    settling_time,
    steady_state_error,
    step_metrics,
    step_metrics_per_channel,
    velocity_error_pct,
)

DT = 1e-4  # [s]
T_TOL = 1e-6  # [s] tolerance on interpolated crossing times (bound ~1e-7 s)
TAU = 0.1  # [s] time constant of the first-order responses


def grid(end: float, dt: float = DT) -> np.ndarray:
    return np.linspace(0.0, end, round(end / dt) + 1)


def first_order(t: np.ndarray, tau: float = TAU) -> np.ndarray:
    return 1.0 - np.exp(-t / tau)


def critically_damped(t: np.ndarray | float, omega: float) -> np.ndarray | float:
    return 1.0 - (1.0 + omega * t) * np.exp(-omega * t)


def underdamped(t: np.ndarray | float, zeta: float, omega: float) -> np.ndarray | float:
    root = math.sqrt(1.0 - zeta**2)
    wd = omega * root
    return 1.0 - np.exp(-zeta * omega * t) * (np.cos(wd * t) + zeta / root * np.sin(wd * t))


# ----------------------------------------------------------------------- step response


def test_first_order_closed_forms() -> None:
    t = grid(1.5)
    y = first_order(t)
    assert rise_time(t, y, 0.0, 1.0) == pytest.approx(TAU * math.log(9.0), abs=T_TOL)
    assert settling_time(t, y, 0.0, 1.0) == pytest.approx(TAU * math.log(50.0), abs=T_TOL)
    assert settling_time(t, y, 0.0, 1.0, band=0.05) == pytest.approx(
        TAU * math.log(20.0), abs=T_TOL
    )
    assert overshoot_pct(y, 0.0, 1.0) == 0.0
    # Mean of exp(-t/τ) over the last 5 % of [0, 1.5 s] is ~exp(-14.6), i.e. ~0.
    assert steady_state_error(t, y, 1.0) == pytest.approx(0.0, abs=1e-6)


def test_rise_time_custom_levels() -> None:
    t = grid(1.5)
    y = first_order(t)
    expected = TAU * math.log(0.95 / 0.05)  # 5 % → 95 %
    assert rise_time(t, y, 0.0, 1.0, low=0.05, high=0.95) == pytest.approx(expected, abs=T_TOL)
    # From t[0] (p = 0 reached at once) to 63.2 % = one time constant.
    level = 1.0 - math.exp(-1.0)
    assert rise_time(t, y, 0.0, 1.0, low=0.0, high=level) == pytest.approx(TAU, abs=T_TOL)


def test_critically_damped_against_brentq() -> None:
    omega = 20.0  # [rad/s]
    t = grid(1.0)
    y = critically_damped(t, omega)
    t10 = brentq(lambda s: critically_damped(s, omega) - 0.1, 0.0, 1.0, xtol=1e-14)
    t90 = brentq(lambda s: critically_damped(s, omega) - 0.9, 0.0, 1.0, xtol=1e-14)
    t98 = brentq(lambda s: critically_damped(s, omega) - 0.98, 0.0, 1.0, xtol=1e-14)
    metrics = step_metrics(t, y, 0.0, 1.0)
    assert metrics.rise_time == pytest.approx(t90 - t10, abs=T_TOL)
    assert metrics.settling_time == pytest.approx(t98, abs=T_TOL)
    assert metrics.overshoot_pct == 0.0


def test_underdamped_overshoot_and_settling() -> None:
    zeta, omega = 0.5, 10.0
    t = grid(3.0)
    y = underdamped(t, zeta, omega)
    expected = 100.0 * math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta**2))
    assert overshoot_pct(y, 0.0, 1.0) == pytest.approx(expected, rel=1e-6)

    ts = settling_time(t, y, 0.0, 1.0)
    # Independent check: ts is a root of |y - 1| = 2 % found by brentq on the
    # analytic response, and the response stays in the band after it.
    k = int(np.searchsorted(t, ts))
    side = math.copysign(1.0, float(underdamped(t[k - 1], zeta, omega)) - 1.0)
    exact = brentq(
        lambda s: (float(underdamped(s, zeta, omega)) - 1.0) * side - 0.02,
        t[k - 1],
        t[k],
        xtol=1e-14,
    )
    assert ts == pytest.approx(exact, abs=T_TOL)
    fine = np.linspace(exact + 1e-9, 3.0, 300001)
    assert np.all(np.abs(underdamped(fine, zeta, omega) - 1.0) <= 0.02)
    assert 0.0 < rise_time(t, y, 0.0, 1.0) < ts


@pytest.mark.parametrize(("initial", "final"), [(0.0, 1.0), (3.0, 1.0), (-0.5, 2.0), (1.0, -4.0)])
def test_affine_invariance_and_falling_steps(initial: float, final: float) -> None:
    t = grid(3.0)
    unit = underdamped(t, 0.5, 10.0)
    y = initial + (final - initial) * unit
    ref = step_metrics(t, unit, 0.0, 1.0)
    got = step_metrics(t, y, initial, final)
    assert got.rise_time == pytest.approx(ref.rise_time, abs=1e-9)
    assert got.settling_time == pytest.approx(ref.settling_time, abs=1e-9)
    assert got.overshoot_pct == pytest.approx(ref.overshoot_pct, rel=1e-9)
    assert got.steady_state_error == pytest.approx(
        (final - initial) * ref.steady_state_error, abs=1e-12
    )


def test_falling_first_order() -> None:
    t = grid(1.5)
    y = 1.0 + 2.0 * np.exp(-t / TAU)  # 3 → 1
    assert rise_time(t, y, 3.0, 1.0) == pytest.approx(TAU * math.log(9.0), abs=T_TOL)
    assert settling_time(t, y, 3.0, 1.0) == pytest.approx(TAU * math.log(50.0), abs=T_TOL)
    assert overshoot_pct(y, 3.0, 1.0) == 0.0
    # Going *below* a falling step's final value is its overshoot.
    y_under = np.concatenate([y[:-1], [0.9]])
    assert overshoot_pct(y_under, 3.0, 1.0) == pytest.approx(5.0)


def test_piecewise_linear_exact_values() -> None:
    # Interpolation is exact on piecewise-linear data.
    assert rise_time([0.0, 1.0], [0.0, 1.0], 0.0, 1.0) == pytest.approx(0.8, abs=1e-12)
    assert rise_time([0.0, 1.0], [1.0, 0.0], 1.0, 0.0) == pytest.approx(0.8, abs=1e-12)
    # Last sample outside the band is y = 2 at t = 6; the signal re-enters the
    # band at y = 1.02, 98 % of the way to t = 7; measured from t[0] = 5.
    t, y = [5.0, 6.0, 7.0], [0.0, 2.0, 1.0]
    assert settling_time(t, y, 0.0, 1.0) == pytest.approx(1.98, abs=1e-12)
    assert overshoot_pct(y, 0.0, 1.0) == pytest.approx(100.0)
    # Re-entering from below the band.
    assert settling_time([0.0, 1.0, 2.0], [0.0, 0.5, 1.0], 0.0, 1.0) == pytest.approx(1.96)


def test_never_reaching_is_inf() -> None:
    t = grid(1.5)
    half = 0.5 * first_order(t)  # stalls at 50 %
    assert rise_time(t, half, 0.0, 1.0) == math.inf
    assert settling_time(t, half, 0.0, 1.0) == math.inf
    assert overshoot_pct(half, 0.0, 1.0) == 0.0
    assert steady_state_error(t, half, 1.0) == pytest.approx(0.5, abs=1e-6)
    flat = np.zeros_like(t)
    metrics = step_metrics(t, flat, 0.0, 1.0)
    assert metrics.rise_time == math.inf
    assert metrics.settling_time == math.inf
    assert metrics.steady_state_error == pytest.approx(1.0)
    # Reaches 90 % but drifts away at the end: rises, never settles.
    drift = first_order(t) - 0.2 * (t > 1.4)
    assert math.isfinite(rise_time(t, drift, 0.0, 1.0))
    assert settling_time(t, drift, 0.0, 1.0) == math.inf


def test_always_inside_band() -> None:
    t = grid(0.5)
    y = np.full_like(t, 1.0)
    metrics = step_metrics(t, y, 0.0, 1.0)
    assert metrics == StepMetrics(0.0, 0.0, 0.0, 0.0)
    wiggle = 1.0 + 0.019 * np.sin(50.0 * t)
    assert settling_time(t, wiggle, 0.0, 1.0) == 0.0
    assert settling_time([2.0], [1.0], 0.0, 1.0) == 0.0  # one sample
    assert rise_time([2.0], [1.0], 0.0, 1.0) == 0.0


def test_steady_state_error() -> None:
    t = grid(1.0)
    assert steady_state_error(t, np.full_like(t, 1.0 - 0.01), 1.0) == pytest.approx(0.01)
    assert steady_state_error(t, np.full_like(t, 1.01), 1.0) == pytest.approx(-0.01)
    # Ramp y = t on 101 samples: the last 10.5 % of the span holds t = 0.90 … 1.00.
    ramp = np.linspace(0.0, 1.0, 101)
    assert steady_state_error(ramp, ramp, 1.0, window=0.105) == pytest.approx(0.05)
    assert steady_state_error(ramp, ramp, 1.0, window=1.0) == pytest.approx(0.5)
    # A tiny window still uses the last sample.
    assert steady_state_error(ramp, ramp, 1.0, window=1e-9) == pytest.approx(0.0)


def test_step_metrics_result_type() -> None:
    t = grid(1.5)
    metrics = step_metrics(t, first_order(t), 0.0, 1.0)
    assert metrics.to_dict() == {
        "rise_time": metrics.rise_time,
        "settling_time": metrics.settling_time,
        "overshoot_pct": metrics.overshoot_pct,
        "steady_state_error": metrics.steady_state_error,
    }
    with pytest.raises(dataclasses.FrozenInstanceError):
        metrics.rise_time = 0.0  # type: ignore[misc]


def test_step_metrics_per_channel() -> None:
    t = grid(1.5)
    y = np.column_stack([first_order(t, 0.1), 2.0 - 3.0 * first_order(t, 0.05), 0.5 * t])
    initial = np.array([0.0, 2.0, 0.0])
    final = np.array([1.0, -1.0, 0.75])
    out = step_metrics_per_channel(t, y, initial, final, band=0.05)
    assert len(out) == 3
    for j, metrics in enumerate(out):
        assert metrics == step_metrics(t, y[:, j], initial[j], final[j], band=0.05)
    assert out[0].rise_time == pytest.approx(0.1 * math.log(9.0), abs=T_TOL)
    assert out[1].rise_time == pytest.approx(0.05 * math.log(9.0), abs=T_TOL)
    assert out[2].rise_time == pytest.approx(1.2, abs=1e-9)  # ramp 0.075 → 0.675 at 0.5/s
    # A scalar initial / final is shared by all channels.
    shared = step_metrics_per_channel(t, y[:, [0, 2]], 0.0, 1.0)
    assert shared[1].rise_time == math.inf  # the ramp reaches 0.75 only


def test_metrics_never_nan() -> None:
    rng = np.random.default_rng(7)
    t = grid(0.2, 1e-3)
    for _ in range(200):
        y = np.cumsum(rng.normal(size=t.size)) * rng.uniform(0.001, 0.2)
        initial, final = rng.normal(size=2)
        metrics = step_metrics(t, y, initial, final)
        assert not any(math.isnan(v) for v in metrics.to_dict().values())
        assert min(metrics.rise_time, metrics.settling_time, metrics.overshoot_pct) >= 0.0


# ----------------------------------------------------------------------- batches


def test_batched_first_order_closed_forms_over_two_leading_axes() -> None:
    """(2, 3) first-order responses, rising and falling: rise τ ln 9, settling τ ln 50."""
    t = grid(1.5)
    taus = np.array([[0.05, 0.1, 0.2], [0.08, 0.12, 0.15]])  # [s]
    initial = np.array([[0.0], [2.0]])  # broadcast over the last leading axis
    final = np.array([[1.0, -1.0, 0.5], [3.0, 0.0, -2.0]])
    y = initial[..., None] + (final - initial)[..., None] * first_order(t, taus[..., None])
    metrics = step_metrics(t, y, initial, final)
    for value in metrics.to_dict().values():
        assert isinstance(value, np.ndarray) and value.shape == (2, 3)
    np.testing.assert_allclose(metrics.rise_time, taus * math.log(9.0), atol=T_TOL)
    np.testing.assert_allclose(metrics.settling_time, taus * math.log(50.0), atol=T_TOL)
    np.testing.assert_array_equal(metrics.overshoot_pct, 0.0)
    # mean of (final - initial) e^{-t/τ} over the last 5 % [T - W, T]: τ/W (e^{-(T-W)/τ} - e^{-T/τ})
    end, width = 1.5, 0.05 * 1.5
    tail = taus / width * (np.exp(-(end - width) / taus) - np.exp(-end / taus))
    np.testing.assert_allclose(metrics.steady_state_error, (final - initial) * tail, rtol=1e-3)


def _first_time(zeta: float, omega: float, level: float, before: float) -> float:
    """The instant the underdamped response reaches ``level`` (it rises until ``before``)."""
    return brentq(lambda s: underdamped(s, zeta, omega) - level, 0.0, before, xtol=1e-14)


def test_batched_second_order_closed_forms() -> None:
    """(ζ, ω_n) grid: overshoot exp(-πζ/√(1-ζ²)), rise t90 - t10 from brentq on the closed form."""
    t = grid(4.0)
    zetas = np.array([0.2, 0.5, 0.7])
    omegas = np.array([8.0, 15.0])  # [rad/s]
    y = np.array([[underdamped(t, z, w) for w in omegas] for z in zetas])  # (3, 2, K)
    metrics = step_metrics(t, y, 0.0, 1.0)
    for i, zeta in enumerate(zetas):
        for j, omega in enumerate(omegas):
            peak = math.pi / (omega * math.sqrt(1.0 - zeta**2))  # the response rises until then

            t10, t90 = (_first_time(zeta, omega, level, peak) for level in (0.1, 0.9))
            assert metrics.rise_time[i, j] == pytest.approx(t90 - t10, abs=T_TOL)
            assert metrics.overshoot_pct[i, j] == pytest.approx(
                100.0 * math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta**2)), rel=1e-6
            )
            # the envelope exp(-ζ ω t)/√(1-ζ²) bounds the settling time from above
            bound = -math.log(0.02 * math.sqrt(1.0 - zeta**2)) / (zeta * omega)
            assert 0.0 < metrics.settling_time[i, j] <= bound + T_TOL


def test_batch_entries_equal_their_signals_alone() -> None:
    rng = np.random.default_rng(11)
    t = grid(0.3, 1e-3)
    y = np.cumsum(rng.normal(size=(4, 5, t.size)), axis=-1) * 0.05
    initial = rng.normal(size=(4, 5))
    final = initial + rng.choice([-1.0, 1.0], size=(4, 5)) * rng.uniform(0.1, 2.0, (4, 5))
    y[0, 0] = initial[0, 0]  # stays at the start: never reached, never settled
    batch = step_metrics(t, y, initial, final)
    assert math.isinf(batch.rise_time[0, 0]) and math.isinf(batch.settling_time[0, 0])
    for i in range(4):
        for j in range(5):
            alone = step_metrics(t, y[i, j], initial[i, j], final[i, j])
            assert {k: v[i, j] for k, v in batch.to_dict().items()} == alone.to_dict()
    # a (1, K) batch keeps its axis; a (K,) signal gives floats
    assert rise_time(t, y[:1, 1], initial[:1, 1], final[:1, 1]).shape == (1,)
    assert isinstance(rise_time(t, y[1, 1], initial[1, 1], final[1, 1]), float)


def test_settling_of_a_hold_signal_with_a_scale() -> None:
    t = grid(1.0)
    y = 0.1 * np.exp(-t / TAU)  # must hold 0; leaves by 0.1 at the start
    # band 2 % of scale 1: inside once 0.1 e^{-t/τ} <= 0.02, at τ ln 5
    assert settling_time(t, y, 0.0, 0.0, scale=1.0) == pytest.approx(TAU * math.log(5.0), abs=T_TOL)
    with pytest.raises(ArgumentError, match=r"^argument final = 0\.0 .*zero step"):
        settling_time(t, y, 0.0, 0.0)
    with pytest.raises(ArgumentError, match=r"^argument scale\[1\] = 0\.0 is invalid"):
        settling_time(t, np.stack([y, y]), 0.0, 0.0, scale=[1.0, 0.0])


def test_summary_writes_never_reached_as_null() -> None:
    t = grid(1.0)
    y = np.stack([first_order(t), 0.5 * first_order(t)])  # the second never reaches 90 %
    summary = step_metrics(t, y, 0.0, 1.0).summary(unit="rad")
    assert list(summary) == [
        "rise_time_s",
        "settling_time_s",
        "overshoot_pct",
        "steady_state_error_rad",
    ]
    assert summary["rise_time_s"][0] == pytest.approx(TAU * math.log(9.0), abs=T_TOL)
    assert summary["rise_time_s"][1] is None and summary["settling_time_s"][1] is None
    assert json_safe(math.inf) is None and json_safe(2.5) == 2.5


def test_batched_bad_arguments_name_the_entry() -> None:
    t = grid(0.1)
    y = np.zeros((2, 3, t.size))
    final = np.ones((2, 3))
    final[1, 2] = 0.0
    with pytest.raises(ArgumentError, match=r"^argument final\[1, 2\] = 0\.0 .*zero step") as info:
        rise_time(t, y, 0.0, final)
    assert info.value.field == "final[1, 2]"
    with pytest.raises(ArgumentError, match=r"^argument initial = 'shape \(4,\)'.*\(2, 3\)"):
        overshoot_pct(y, np.zeros(4), 1.0)
    with pytest.raises(ArgumentError, match=r"^argument y = 'shape \(2, 3, 5\)'"):
        settling_time(t, y[..., :5], 0.0, 1.0)
    y[1, 0, 4] = np.nan
    with pytest.raises(ArgumentError, match=r"^argument y\[1, 0, 4\] = nan"):
        steady_state_error(t, y, 1.0)


# ----------------------------------------------------------------------- step errors


def test_step_bad_inputs() -> None:
    t = grid(0.1)
    y = first_order(t)
    with pytest.raises(ArgumentError, match=r"^argument t = 'shape \(0,\)' is invalid"):
        rise_time([], [], 0.0, 1.0)
    with pytest.raises(
        ArgumentError, match=r"^argument y = 'shape \(1000,\)' is invalid.*\(1001,\)"
    ):
        rise_time(t, y[:-1], 0.0, 1.0)
    bad = y.copy()
    bad[5] = np.nan
    with pytest.raises(ArgumentError, match=r"^argument y\[5\] = nan is invalid: finite"):
        settling_time(t, bad, 0.0, 1.0)
    with pytest.raises(ArgumentError, match=r"^argument y\[0\] = inf"):
        overshoot_pct([math.inf], 0.0, 1.0)
    with pytest.raises(ArgumentError, match=r"^argument t\[3\] = .*strictly increasing"):
        steady_state_error([0.0, 1.0, 2.0, 2.0], [0.0, 0.0, 0.0, 0.0], 1.0)
    with pytest.raises(ArgumentError, match=r"^argument t\[2\] = .*strictly increasing"):
        rise_time([0.0, 2.0, 1.0], [0.0, 0.5, 1.0], 0.0, 1.0)
    with pytest.raises(ArgumentError, match=r"^argument t\[1\] = nan"):
        rise_time([0.0, math.nan], [0.0, 1.0], 0.0, 1.0)
    with pytest.raises(
        ArgumentError, match=r"^argument final = 1\.0 is invalid: .*zero step"
    ) as info:
        step_metrics(t, y, 1.0, 1.0)
    assert info.value.field == "final"
    with pytest.raises(ArgumentError, match=r"^argument final = nan"):
        overshoot_pct(y, 0.0, math.nan)
    with pytest.raises(ArgumentError, match=r"^argument y = 'shape \(0,\)'"):
        overshoot_pct([], 0.0, 1.0)
    with pytest.raises(ArgumentError, match=r"^argument y = 'shape \(1001, 1\)'"):
        rise_time(t, y[:, None], 0.0, 1.0)
    with pytest.raises(
        ArgumentError, match=r"^argument y = 'abc' is invalid: an array of real numbers"
    ):
        rise_time([0.0, 1.0, 2.0], "abc", 0.0, 1.0)
    with pytest.raises(ArgumentError, match=r"^argument band = 0\.0"):
        settling_time(t, y, 0.0, 1.0, band=0.0)
    with pytest.raises(ArgumentError, match=r"^argument high = 0\.1"):
        rise_time(t, y, 0.0, 1.0, low=0.1, high=0.1)
    with pytest.raises(ArgumentError, match=r"^argument low = -0\.1"):
        rise_time(t, y, 0.0, 1.0, low=-0.1)
    with pytest.raises(ArgumentError, match=r"^argument high = 1\.5"):
        rise_time(t, y, 0.0, 1.0, high=1.5)
    for window in (0.0, 1.5, math.nan):
        with pytest.raises(ArgumentError, match=r"^argument window = "):
            steady_state_error(t, y, 1.0, window=window)
    with pytest.raises(ArgumentError, match=r"^argument initial = "):
        rise_time(t, y, [0.0, 1.0], 1.0)


def test_per_channel_bad_inputs() -> None:
    t = grid(0.1)
    y = np.column_stack([first_order(t), first_order(t)])
    with pytest.raises(ArgumentError, match=r"^argument channel\[1\]\.final = 0\.0 is invalid"):
        step_metrics_per_channel(t, y, 0.0, [1.0, 0.0])
    with pytest.raises(ArgumentError, match=r"^argument final = 'shape \(3,\)'.*\(2,\)"):
        step_metrics_per_channel(t, y, 0.0, [1.0, 1.0, 1.0])
    with pytest.raises(ArgumentError, match=r"^argument y = 'shape \(1001,\)'"):
        step_metrics_per_channel(t, y[:, 0], 0.0, 1.0)
    with pytest.raises(ArgumentError, match=r"^argument y = 'shape \(1001, 0\)'"):
        step_metrics_per_channel(t, y[:, :0], 0.0, 1.0)
    bad = y.copy()
    bad[7, 1] = -np.inf
    with pytest.raises(ArgumentError, match=r"^argument y\[7, 1\] = -inf"):
        step_metrics_per_channel(t, bad, 0.0, 1.0)


# ----------------------------------------------------------------------- grasp metrics


def line(t: np.ndarray, start: np.ndarray, velocity: np.ndarray) -> np.ndarray:
    return start + t[:, None] * velocity


def test_position_error_pct() -> None:
    start = np.array([0.01, 0.02, -0.025])
    target = start + np.array([0.06, 0.08, 0.0])  # 0.1 m away
    s = np.linspace(0.0, 0.95, 200)[:, None]
    x = start + s * (target - start)
    assert position_error_pct(x, target) == pytest.approx(5.0)
    # Explicit start: the error is relative to ‖target − start‖ = 0.05 m.
    other = target - np.array([0.0, 0.05, 0.0])
    assert position_error_pct(x, target, start=other) == pytest.approx(10.0)
    assert position_error_pct(np.vstack([x, target]), target) == 0.0


def test_contact_time_straight_line() -> None:
    t = grid(1.0)
    p0 = np.array([0.0, 0.0, 0.0])
    v = np.array([0.1, 0.05, 0.0])  # [m/s]
    x = line(t, p0, v)
    normal = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    obj = np.array([0.03, 0.02, 0.01])  # off the fingertip's path: the plane matters
    target = obj + 0.005 * normal
    expected = float((obj - p0) @ normal / (v @ normal))  # = 1/3 s
    assert expected == pytest.approx(1.0 / 3.0)
    assert contact_time(t, x, obj, target) == pytest.approx(expected, abs=1e-12)
    xdot = np.broadcast_to(v, x.shape)
    assert contact_speed(t, x, xdot, obj, target) == pytest.approx(float(np.linalg.norm(v)))
    assert velocity_error_pct(t, x, xdot, obj, target) == pytest.approx(100.0)
    # The time axis is absolute: shifting t shifts the contact time.
    assert contact_time(t + 2.0, x, obj, target) == pytest.approx(expected + 2.0, abs=1e-12)


def test_exponential_approach_soft_landing() -> None:
    tau = 0.05  # [s]
    t = grid(0.5)
    start = np.array([0.02, 0.0, -0.025])
    target = np.array([0.05, 0.04, -0.025])
    decay = np.exp(-t / tau)[:, None]
    x = target + (start - target) * decay
    xdot = (target - start) / tau * decay
    obj = start + (target - start) * (1.0 - math.exp(-5.0))  # reached at t = 5τ
    assert contact_time(t, x, obj, target) == pytest.approx(5.0 * tau, abs=T_TOL)
    speed = float(np.linalg.norm(target - start)) / tau * math.exp(-5.0)
    assert contact_speed(t, x, xdot, obj, target) == pytest.approx(speed, rel=1e-5)
    error = velocity_error_pct(t, x, xdot, obj, target)
    assert error == pytest.approx(100.0 * math.exp(-5.0), rel=1e-5)  # 0.67 %
    assert error < 1.0


def test_no_contact_is_inf() -> None:
    t = grid(0.2)
    x = line(t, np.zeros(3), np.array([0.1, 0.0, 0.0]))  # reaches x = 0.02 m
    xdot = np.tile([0.1, 0.0, 0.0], (t.size, 1))
    obj, target = np.array([0.05, 0.0, 0.0]), np.array([0.06, 0.0, 0.0])
    assert contact_time(t, x, obj, target) == math.inf
    assert contact_speed(t, x, xdot, obj, target) == math.inf
    assert velocity_error_pct(t, x, xdot, obj, target) == math.inf
    # Moving away from the surface never touches it either.
    assert contact_time(t, -x, obj, target) == math.inf


def test_starting_in_contact() -> None:
    t = grid(0.1)
    x = np.tile([0.06, 0.0, 0.0], (t.size, 1))
    still = np.zeros_like(x)
    obj, target = np.array([0.05, 0.0, 0.0]), np.array([0.07, 0.0, 0.0])
    assert contact_time(t, x, obj, target) == t[0]
    assert contact_speed(t, x, still, obj, target) == 0.0
    assert velocity_error_pct(t, x, still, obj, target) == 0.0  # max speed is 0


def test_force_overshoot_known_bump() -> None:
    t = grid(1.0)
    force, bump, tau = 2.0, 0.25, 0.01  # [N], [-], [s]
    magnitude = force * (1.0 - np.exp(-t / tau)) + bump * force * np.exp(-(((t - 0.2) / 0.02) ** 2))
    direction = np.column_stack([np.cos(3.0 * t), np.sin(3.0 * t), np.zeros_like(t)])
    f = magnitude[:, None] * direction
    assert force_overshoot_pct(t, f) == pytest.approx(100.0 * bump, rel=1e-6)
    assert force_overshoot_pct(t, magnitude) == pytest.approx(100.0 * bump, rel=1e-6)
    assert force_overshoot_pct(t, -magnitude) == pytest.approx(100.0 * bump, rel=1e-6)
    assert force_overshoot_pct(t, f, final=2.5) == 0.0
    assert force_overshoot_pct(t, f, final=1.25) == pytest.approx(100.0, rel=1e-6)
    smooth = force * (1.0 - np.exp(-t / tau))
    assert force_overshoot_pct(t, smooth) == pytest.approx(0.0, abs=1e-9)


def test_force_overshoot_zero_final() -> None:
    t = grid(0.1)
    zero = np.zeros((t.size, 3))
    assert force_overshoot_pct(t, zero) == 0.0
    tap = zero.copy()
    tap[10, 2] = 1.0  # a tap, then no force
    assert force_overshoot_pct(t, tap) == math.inf
    assert force_overshoot_pct(t, tap, atol=2.0) == 0.0


def test_max_deviation_and_abs_error() -> None:
    t = grid(1.0)
    ref = line(t, np.zeros(3), np.array([0.05, 0.0, 0.0]))
    offset = 0.003 * np.sin(np.pi * t) ** 2  # peak 3 mm at t = 0.5 s
    x = ref + offset[:, None] * np.array([0.0, 0.6, 0.8])
    assert max_deviation(x, ref) == pytest.approx(0.003, rel=1e-12)
    assert max_deviation(x, x) == 0.0
    assert max_deviation([1.0, 2.0], [1.5, 1.0]) == pytest.approx(1.0)
    assert max_abs_error([[1.0, -2.0], [0.5, 0.0]], [[1.0, 1.0], [0.0, 0.0]]) == 3.0
    assert max_abs_error(2.0, 1.5) == 0.5


def test_grasp_bad_inputs() -> None:
    t = grid(0.01)
    x = line(t, np.zeros(3), np.array([0.1, 0.0, 0.0]))
    xdot = np.tile([0.1, 0.0, 0.0], (t.size, 1))
    obj, target = np.array([0.05, 0.0, 0.0]), np.array([0.06, 0.0, 0.0])
    with pytest.raises(ArgumentError, match=r"^argument target = .*away from start"):
        position_error_pct(x, x[0])
    with pytest.raises(ArgumentError, match=r"^argument target = .*away from start"):
        position_error_pct(x, target, start=target)
    with pytest.raises(ArgumentError, match=r"^argument x = 'shape \(0, 3\)'"):
        position_error_pct(np.zeros((0, 3)), target)
    with pytest.raises(ArgumentError, match=r"^argument target = 'shape \(2,\)'"):
        position_error_pct(x, [0.0, 1.0])
    with pytest.raises(ArgumentError, match=r"^argument target = .*away from obj"):
        contact_time(t, x, obj, obj)
    with pytest.raises(ArgumentError, match=r"^argument x = 'shape \(100, 3\)'.*K = 101"):
        contact_time(t, x[:-1], obj, target)
    with pytest.raises(ArgumentError, match=r"^argument xdot = 'shape \(101, 2\)'"):
        contact_speed(t, x, xdot[:, :2], obj, target)
    with pytest.raises(ArgumentError, match=r"^argument xdot = 'shape \(100, 3\)'"):
        velocity_error_pct(t, x, xdot[:-1], obj, target)
    bad = x.copy()
    bad[4, 1] = np.nan
    with pytest.raises(ArgumentError, match=r"^argument x\[4, 1\] = nan"):
        contact_time(t, bad, obj, target)
    with pytest.raises(ArgumentError, match=r"^argument obj\[0\] = inf"):
        contact_time(t, x, [math.inf, 0.0, 0.0], target)
    with pytest.raises(ArgumentError, match=r"^argument t\[1\] = "):
        contact_time(np.zeros(t.size), x, obj, target)
    with pytest.raises(ArgumentError, match=r"^argument final = -1\.0"):
        force_overshoot_pct(t, xdot, final=-1.0)
    with pytest.raises(ArgumentError, match=r"^argument f = 'shape \(100, 3\)'"):
        force_overshoot_pct(t, xdot[:-1])
    with pytest.raises(ArgumentError, match=r"^argument atol = -1\.0"):
        force_overshoot_pct(t, xdot, atol=-1.0)
    with pytest.raises(ArgumentError, match=r"^argument x_ref = 'shape \(100, 3\)'.*\(101, 3\)"):
        max_deviation(x, x[:-1])
    with pytest.raises(ArgumentError, match=r"^argument x = 'shape \(0,\)'"):
        max_deviation([], [])
    with pytest.raises(ArgumentError, match=r"^argument x = 'shape \(2, 2, 2\)'"):
        max_deviation(np.zeros((2, 2, 2)), np.zeros((2, 2, 2)))
    with pytest.raises(ArgumentError, match=r"^argument y_ref = 'shape \(3,\)'"):
        max_abs_error([1.0, 2.0], [1.0, 2.0, 3.0])
    with pytest.raises(ArgumentError, match=r"^argument y_ref\[1\] = nan"):
        max_abs_error([1.0, 2.0], [1.0, math.nan])
