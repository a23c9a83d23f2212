"""Sensor faults against exact truths: delay, bias, dropout, quantisation, encoder noise."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import stats

from multifinger.control import HandController
from multifinger.exceptions import SpecError
from multifinger.scenarios import loads_scenario, scenario
from multifinger.simulation import SensorFaults, Simulator


def _open_loop(faults: SensorFaults | None, duration: float = 0.5):
    """Test 2's approach with a controller that ignores the force (no impedance, no eq. 34
    feed-forward): the plant's motion, hence the true force, does not depend on the sensor."""
    sim, q0 = scenario("paper-test2-no-impedance").build()
    ctrl = HandController(sim.plant, compensate_contact=False)
    return Simulator(sim.plant, ctrl, sim.reference, sim.contact, sensors=faults).run(duration, q0)


def _run(faults: SensorFaults, name: str = "tripod-hold", duration: float = 0.5):
    sc = dataclasses.replace(scenario(name), duration=duration, sensors=faults)
    return sc.run()


def test_delay_open_loop_exact_shift() -> None:
    """The true force does not depend on the delay here, so measured = true shifted by d."""
    clean = _open_loop(None)
    for delay in (1, 4, 25):
        r = _open_loop(SensorFaults(force_delay=delay))
        assert np.array_equal(r.contact_force, clean.contact_force)  # same plant motion
        assert np.array_equal(r.measured_force[delay:], clean.contact_force[:-delay])
        assert np.array_equal(
            r.measured_force[:delay], np.repeat(clean.contact_force[:1], delay, 0)
        )


def test_bias_shifts_the_mean_by_the_bias() -> None:
    bias = (0.01, -0.02, 0.005)
    r = _open_loop(SensorFaults(force_bias=bias))
    assert np.allclose(r.measured_force - r.contact_force, bias, atol=1e-15)


def test_dropout_holds_the_last_value_at_the_documented_rate() -> None:
    p = 0.3
    r = _open_loop(SensorFaults(force_dropout=p, seed=7), duration=2.0)
    tip = 0  # f1_tip carries the spring
    meas, true = r.measured_force[:, tip], r.contact_force[:, tip]
    fresh = np.all(meas == true, axis=1)
    held = np.all(meas[1:] == meas[:-1], axis=1) & ~fresh[1:]
    assert np.all(fresh[1:] | held)  # every reading is fresh or the previous one held
    dropped = (~fresh[1:]).sum()
    k = len(fresh) - 1
    lo, hi = stats.binom.ppf([0.0005, 0.9995], k, p)  # a 99.9 % binomial bound
    assert lo <= dropped <= hi, (dropped, lo, hi)


def test_quantised_readings_are_multiples_of_the_step() -> None:
    step = 0.004
    r = _open_loop(SensorFaults(force_quantization=step))
    ratio = r.measured_force / step
    assert np.allclose(ratio, np.round(ratio), atol=1e-9)
    assert np.abs(r.measured_force - r.contact_force).max() <= step / 2 + 1e-12


def test_encoder_noise_perturbs_only_what_the_controller_sees() -> None:
    sc = dataclasses.replace(scenario("paper-test1-step"), duration=0.5)
    clean = sc.run()
    noisy = dataclasses.replace(sc, sensors=SensorFaults(encoder_position_std=1e-3, seed=1)).run()
    sim, _ = dataclasses.replace(sc, sensors=SensorFaults(encoder_position_std=1e-3)).build()
    assert sim.controller.model is not sim.plant  # its kinematics run on the noisy angles
    error = np.abs(noisy.q - clean.q).max()
    assert 1e-5 < error < 0.05  # the loop is perturbed, boundedly


def test_faults_are_reproducible_and_seeded() -> None:
    f = SensorFaults(force_dropout=0.2, force_quantization=0.001, seed=3)
    a, b = _run(f, duration=0.3), _run(f, duration=0.3)
    c = _run(dataclasses.replace(f, seed=4), duration=0.3)
    assert np.array_equal(a.measured_force, b.measured_force)
    assert not np.array_equal(a.measured_force, c.measured_force)


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("force_delay", "-1", r"sensors.force_delay = -1"),
        ("force_delay", "1.5", r"sensors.force_delay = 1.5"),
        ("force_dropout", "1.0", r"sensors.force_dropout = 1.0 .* \[0, 1\)"),
        ("force_quantization", "-0.1", r"sensors.force_quantization"),
        ("encoder_position_std", "-1e-3", r"sensors.encoder_position_std"),
        ("force_bias", "[0.0, 1.0]", r"sensors.force_bias"),
    ],
)
def test_bad_sensor_faults_name_the_field(key: str, value: str, match: str) -> None:
    text = f"""
name = "s"
hand = "paper"
duration = 0.1
[reference]
type = "step"
final = 0.1
[sensors]
{key} = {value}
"""
    with pytest.raises(SpecError, match=match):
        loads_scenario(text)
