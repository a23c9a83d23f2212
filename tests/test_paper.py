"""The paper's reproduction: results.json, figures, runs and the closed-form checks."""

from __future__ import annotations

import json
import math
import re
import struct

import numpy as np
import pytest
from scipy.optimize import brentq

from multifinger.paper import (
    PAPER_RESULTS,
    RUNS,
    critically_damped_step_metrics,
    reproduce,
    results_table,
    run_experiments,
)
from multifinger.paper.figures import make_figures
from multifinger.simulation import SimulationResult

SCALE = 0.5
#: Durations of the built-in paper scenarios [s] (their TOML files).
DURATIONS = {
    "paper-test1-sine": 6.0,
    "paper-test1-step": 2.0,
    "paper-test2": 3.0,
    "paper-test2-no-impedance": 3.0,
    "paper-test3": 3.0,
}
REQUIRED_KEYS = (
    "test1.sine.max_abs_error_rad",
    "test1.step.rise_time_s",
    "test1.step.settling_time_s",
    "test1.step.overshoot_pct",
    "test2.with_impedance.position_error_pct",
    "test2.with_impedance.velocity_error_pct",
    "test2.with_impedance.contact_force_overshoot_pct",
    "test2.without_impedance.position_error_pct",
    "test2.without_impedance.velocity_error_pct",
    "test3.max_tip_deviation_mm",
    "test3.snr_db",
)
#: Figures like the paper's Figures 6-13.
FIGURES = tuple(f"fig{n:02d}" for n in range(6, 14))
TARGET = np.array([0.115, 0.1537, -0.025])
OBJECT = np.array([0.118, 0.1527, -0.025])
WN = 10.0  # 1 / (time constant 0.1 s)


def dotted(data, key):
    node = data
    for part in key.split("."):
        assert isinstance(node, dict) and part in node, key
        node = node[part]
    return node


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    """One reproduction for the whole file: ``reproduce()``'s folder and dict, and what it
    simulated and drew (its :class:`Experiments` and the figure objects it saved as PNGs)."""
    import multifinger.paper.experiments as experiments_module
    import multifinger.paper.figures as figures_module

    seen = {}

    def run_experiments_seen(*args, **kwargs):
        seen["exp"] = run_experiments(*args, **kwargs)
        return seen["exp"]

    def make_figures_seen(exp):
        seen["figs"] = make_figures(exp)
        return seen["figs"]

    out = tmp_path_factory.mktemp("paper")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(experiments_module, "run_experiments", run_experiments_seen)
        mp.setattr(figures_module, "make_figures", make_figures_seen)
        results = reproduce(out, duration_scale=SCALE)
    yield out, results, seen["exp"], seen["figs"]
    import matplotlib.pyplot as plt

    for fig in seen["figs"].values():
        plt.close(fig)


@pytest.fixture(scope="module")
def paper_out(reproduction):
    return reproduction[:2]


@pytest.fixture(scope="module")
def results(paper_out):
    return json.loads((paper_out[0] / "results.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def runs(paper_out):
    return {
        name: SimulationResult.load_npz(paper_out[0] / "runs" / f"{name}.npz") for name in DURATIONS
    }


# --------------------------------------------------------------------------- results.json
def test_results_json_is_what_reproduce_returns(paper_out, results):
    assert results == paper_out[1]


@pytest.mark.parametrize("key", REQUIRED_KEYS)
def test_required_key_is_a_finite_number(results, key):
    value = dotted(results, key)
    assert value is None or (
        isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    ), (key, value)
    # at this length every metric exists (contact happens, the step settles)
    assert value is not None, key


def test_paper_values_are_the_papers(results):
    assert results["paper"] == PAPER_RESULTS
    paper = results["paper"]
    # Section 4.2 as printed in the paper
    assert paper["test2"]["with_impedance"]["position_error_pct"] == 0.6
    assert paper["test2"]["without_impedance"]["position_error_pct"] == 0.69
    assert paper["test2"]["without_impedance"]["velocity_error_pct"] == 100.0
    assert paper["test2"]["gains"] == {"kf1": 1.8089, "kf2": 1.0, "kp": 1.0, "kv": 1.0}
    assert paper["test1"]["step"]["overshoot_pct"] == 0.0


def test_results_record_the_scenarios(results):
    assert results["test2"]["gains"] == {"kf1": 1.8089, "kf2": 1.0, "kp": 1.0, "kv": 1.0}
    assert results["test1"]["step"]["amplitude_deg"] == pytest.approx(20.0, rel=1e-12)
    assert results["simulated_s"] == pytest.approx(SCALE * sum(DURATIONS.values()), rel=1e-9)


# --------------------------------------------------------------------------- files
def test_figures_are_valid_pngs(paper_out, results):
    out = paper_out[0]
    pngs = sorted(out.glob("*.png"))
    assert sorted(p.name for p in pngs) == sorted(results["figures"])
    for prefix in FIGURES:
        assert [p for p in pngs if p.name.startswith(prefix)], prefix
    for p in pngs:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n", p.name
        assert data[12:16] == b"IHDR"
        width, height = struct.unpack(">II", data[16:24])
        assert width >= 300 and height >= 200, (p.name, width, height)
        assert len(data) > 10_000, p.name
        assert data[-8:-4] == b"IEND"
        from PIL import Image

        with Image.open(p) as im:
            im.load()
            pixels = np.asarray(im.convert("L"), dtype=float)
        assert pixels.std() > 1.0, f"{p.name} looks blank"


@pytest.fixture(scope="module")
def figures(reproduction):
    """The figures of the PNGs the reproduction wrote, and the runs they show."""
    return reproduction[2], reproduction[3]


def _texts(fig):
    return " ".join(t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text")))


def test_fig07_coinciding_errors_are_told_apart(figures):
    exp, figs = figures
    ax = figs["fig07_step_errors_finger1.png"].axes[0]
    lines = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]
    assert [ln.get_label() for ln in lines] == ["f1_mcp", "f1_pip", "f1_dip"]
    styles = {(ln.get_linestyle(), ln.get_marker()) for ln in lines}
    assert len(styles) == 3, styles  # each curve its own dash pattern and marker
    assert len({ln.get_linestyle() for ln in lines}) == 3
    # the curves do coincide, and the figure says so with the measured spread
    e = np.degrees(exp.results["step"].joint_error[:, :3])
    spread = float(np.ptp(e, axis=1).max())
    assert spread < 1e-6
    assert "coincide" in _texts(figs["fig07_step_errors_finger1.png"])
    assert f"{spread:.1g}°" in _texts(figs["fig07_step_errors_finger1.png"])


def test_fig12_density_axis_is_labelled(figures):
    _, figs = figures
    ax = figs["fig12_noise_parameters.png"].axes[0]
    assert ax.get_ylabel() == "probability density [1/mN]"
    # the bars are a density in 1/mN: their area is 1
    bars = [p for p in ax.patches if p.get_width() > 0]
    assert sum(p.get_width() * p.get_height() for p in bars) == pytest.approx(1.0, rel=1e-9)


def test_fig13_shows_the_difference_of_the_runs(figures):
    exp, figs = figures
    fig = figs["fig13_response_under_noise.png"]
    assert len(fig.axes) == 4
    noisy, clean = exp.results["noisy"], exp.results["with_impedance"]
    for k, ax in enumerate(fig.axes[1::2]):  # right column: noisy - noise-free [um]
        assert "[µm]" in ax.get_ylabel()
        _, d = ax.get_lines()[0].get_data()
        expected = (noisy.tip_positions[:, 0, k] - clean.tip_positions[:, 0, k]) * 1e6
        np.testing.assert_allclose(d, expected, rtol=1e-12, atol=1e-9)
        assert 0 < np.abs(d).max() < 1e3  # some µm: invisible at the mm scale on the left
    left = fig.axes[0].get_lines()[:2]
    assert left[0].get_linestyle() != left[1].get_linestyle()
    assert left[0].get_linewidth() != left[1].get_linewidth()


@pytest.mark.parametrize("name", ["fig09_contact_force.png", "fig11_noisy_contact_force.png"])
def test_force_at_t0_is_explained(figures, name):
    _, figs = figures
    # fingertip 1 starts at (135, 100) mm, its object point is (118, 152.7) mm, k = 1 N/m
    gap_mm = math.hypot(135.0 - 118.0, 100.0 - 152.7)
    assert gap_mm == pytest.approx(55.37, abs=0.01)
    text = _texts(figs[name])
    assert f"feels {gap_mm * 1.0:.1f} mN" in text
    assert f"{gap_mm:.1f} mm from its object point" in text
    assert "acts at every distance" in text


def test_runs_load(runs):
    assert set(runs) == set(RUNS.values())
    for name, r in runs.items():
        assert r.metadata["scenario"] == name
        assert r.t[-1] == pytest.approx(SCALE * DURATIONS[name], abs=1e-9)
        assert r.n_samples == round(SCALE * DURATIONS[name] / 1e-3) + 1
        assert np.isfinite(r.q).all()


# --------------------------------------------------------------------------- Test 1
def _closed_form(wn: float) -> dict[str, float]:
    """Levels of y = 1 - (1 + u) e^-u, u = wn t, solved here with brentq."""

    def t_at(p: float) -> float:
        return brentq(lambda u: 1.0 - (1.0 + u) * math.exp(-u) - p, 1e-9, 40.0) / wn

    return {"rise_time_s": t_at(0.9) - t_at(0.1), "settling_time_s": t_at(0.98)}


def test_critically_damped_closed_form():
    ours = _closed_form(WN)
    assert ours["rise_time_s"] == pytest.approx(0.3357, abs=1e-4)
    assert ours["settling_time_s"] == pytest.approx(0.5834, abs=1e-4)
    cf = critically_damped_step_metrics(WN)
    assert cf["rise_time_s"] == pytest.approx(ours["rise_time_s"], rel=1e-9)
    assert cf["settling_time_s"] == pytest.approx(ours["settling_time_s"], rel=1e-9)
    assert cf["overshoot_pct"] == 0.0
    # time scales as 1 / wn
    assert critically_damped_step_metrics(2 * WN)["rise_time_s"] == pytest.approx(
        ours["rise_time_s"] / 2, rel=1e-9
    )


def test_step_metrics_match_the_closed_form(results):
    step = results["test1"]["step"]
    cf = _closed_form(WN)
    assert step["rise_time_s"] == pytest.approx(cf["rise_time_s"], rel=0.02)
    assert step["settling_time_s"] == pytest.approx(cf["settling_time_s"], rel=0.02)
    assert step["overshoot_pct"] == pytest.approx(0.0, abs=1e-6)
    assert step["closed_form"]["rise_time_s"] == pytest.approx(cf["rise_time_s"], rel=1e-9)


def test_step_rise_time_from_the_run(runs, results):
    r = runs["paper-test1-step"]
    j = r.joint_names.index(results["test1"]["step"]["joint"])
    y = r.q[:, j] / math.radians(20.0)
    assert np.all(np.diff(y) >= -1e-12)  # monotone: no overshoot
    t10, t90 = np.interp([0.1, 0.9], y, r.t)
    assert results["test1"]["step"]["rise_time_s"] == pytest.approx(t90 - t10, abs=2e-3)
    assert y.max() <= 1.0 + 1e-6


def test_sine_start_up_error_is_the_closed_form(results, runs):
    # e'' + 2 wn e' + wn^2 e = 0 with e(0) = 0, e'(0) = A w: e = A w t exp(-wn t),
    # largest at t = 1/wn: A w / (wn e)
    expected = 0.2 * math.pi / WN / math.e
    assert expected == pytest.approx(0.0231, abs=1e-4)
    assert results["test1"]["sine"]["max_abs_error_rad"] == pytest.approx(expected, rel=0.03)
    r = runs["paper-test1-sine"]
    k = int(np.argmax(np.abs(r.joint_error).max(axis=1)))
    assert r.t[k] == pytest.approx(1.0 / WN, abs=0.02)
    # after the transient the joints track closely
    assert results["test1"]["sine"]["max_abs_error_after_transient_rad"] < 0.1 * expected


# --------------------------------------------------------------------------- Test 2
def _contact_speed(r: SimulationResult) -> float:
    """Fingertip-1 speed when it crosses the object's plane (normal towards the target)."""
    n = (TARGET - OBJECT) / np.linalg.norm(TARGET - OBJECT)
    s = (r.tip_positions[:, 0] - OBJECT) @ n
    k = int(np.flatnonzero(s >= 0)[0])
    speed = np.linalg.norm(r.tip_velocities[:, 0], axis=1)
    a = -s[k - 1] / (s[k] - s[k - 1])
    return float(speed[k - 1] + a * (speed[k] - speed[k - 1]))


def test_impedance_slows_the_contact(results, runs):
    with_imp = _contact_speed(runs["paper-test2"])
    without = _contact_speed(runs["paper-test2-no-impedance"])
    assert with_imp < 0.3 * without
    t2 = results["test2"]
    assert t2["with_impedance"]["contact_speed_mm_s"] == pytest.approx(with_imp * 1e3, rel=0.05)
    assert t2["without_impedance"]["contact_speed_mm_s"] == pytest.approx(without * 1e3, rel=0.05)


def test_without_impedance_reaches_the_target(results, runs):
    r = runs["paper-test2-no-impedance"]
    err_mm = float(np.linalg.norm(r.tip_positions[-1, 0] - TARGET)) * 1e3
    assert err_mm < 0.01
    assert results["test2"]["without_impedance"]["final_tip_error_mm"] == pytest.approx(
        err_mm, abs=1e-9
    )
    # with impedance the fingertip stops short of the target, off the object
    w = runs["paper-test2"]
    assert np.linalg.norm(w.tip_positions[-1, 0] - TARGET) * 1e3 > 10 * err_mm


# --------------------------------------------------------------------------- Test 3
def test_noise_matches_snr_and_signal_power(results, runs):
    t3 = results["test3"]
    noisy, clean = runs["paper-test3"], runs["paper-test2"]
    power = float(np.mean(clean.contact_force[:, 0, :] ** 2))
    assert t3["signal_power_N2"] == pytest.approx(power, rel=1e-12)
    sigma = math.sqrt(power / 10 ** (t3["snr_db"] / 10))
    assert t3["noise_std_N"] == pytest.approx(sigma, rel=1e-12)
    applied = noisy.measured_force - noisy.contact_force
    assert np.std(applied) == pytest.approx(sigma, rel=0.03)
    # the measured SNR of the contact fingertip's force
    snr = 10 * math.log10(power / np.mean(applied[:, 0, :] ** 2))
    assert snr == pytest.approx(t3["snr_db"], abs=0.3)
    deviation = np.linalg.norm(noisy.tip_positions[:, 0] - clean.tip_positions[:, 0], axis=1)
    assert t3["max_tip_deviation_mm"] == pytest.approx(deviation.max() * 1e3, rel=1e-6)
    assert 0 < t3["max_tip_deviation_mm"] < 1.0  # the disturbance is rejected


# --------------------------------------------------------------------------- table, determinism
def test_results_table_shows_the_papers_values(results):
    table = results_table(results)
    assert re.search(r"(?<![\d.])0\.6(?![\d])", table)
    assert "0.69" in table
    assert re.search(r"(?<![\d.])100(?![\d])", table)
    assert f"{results['test1']['step']['rise_time_s']:.4g}" in table
    md = results_table(results, markdown=True)
    assert md.splitlines()[0].startswith("| quantity |")
    assert "0.69" in md


def test_reproduce_is_deterministic(tmp_path, results):
    again = reproduce(tmp_path, duration_scale=SCALE, figures=False)
    assert not list(tmp_path.glob("*.png"))
    strip = ("wall_s", "figures")
    a = {k: v for k, v in results.items() if k not in strip}
    b = {
        k: v
        for k, v in json.loads((tmp_path / "results.json").read_text()).items()
        if k not in strip
    }
    assert a == b
    assert {k: v for k, v in again.items() if k not in strip} == b
