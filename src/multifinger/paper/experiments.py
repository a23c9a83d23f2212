"""The paper's three tests as one reproducible run: simulations, metrics, results.json.

:func:`run_experiments` simulates the named scenarios ``paper-test1-sine``,
``paper-test1-step``, ``paper-test2``, ``paper-test2-no-impedance`` and
``paper-test3`` and computes the metrics defined in ``docs/control.md``;
:func:`reproduce` also writes the figures, the runs and ``results.json``.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from multifinger import metrics
from multifinger.paper.values import PAPER_RESULTS
from multifinger.scenarios import Scenario, scenario
from multifinger.simulation import SimulationResult

log = logging.getLogger(__name__)

#: Scenario names of the paper's runs, by role.
RUNS = {
    "sine": "paper-test1-sine",
    "step": "paper-test1-step",
    "with_impedance": "paper-test2",
    "without_impedance": "paper-test2-no-impedance",
    "noisy": "paper-test3",
}
#: The joint whose step response the paper's Figure 7 details.
STEP_JOINT = "f1_mcp"


@dataclass
class Experiments:
    """The five runs of the paper's tests and their scenarios."""

    scenarios: dict[str, Scenario]
    results: dict[str, SimulationResult]
    wall_s: float


def run_experiments(duration_scale: float = 1.0) -> Experiments:
    """Simulate the paper's Tests 1-3.

    Args:
        duration_scale: Multiplies every scenario's duration (e.g. 0.25 for a
            quick check); 1 reproduces the paper's runs.
    """
    start = time.perf_counter()
    scenarios, results = {}, {}
    for role, name in RUNS.items():
        sc = scenario(name)
        if duration_scale != 1.0:
            sc = replace(sc, duration=sc.duration * duration_scale)
        log.info("running %s (%.1f s simulated)", name, sc.duration)
        scenarios[role] = sc
        results[role] = sc.run()
    return Experiments(scenarios, results, time.perf_counter() - start)


#: JSON has no inf: a metric that does not exist (inf) becomes null.
_finite = metrics.json_safe


def _tip_metrics(sc: Scenario, r: SimulationResult) -> dict[str, Any]:
    """Test 2 metrics for fingertip 1 (definitions in docs/control.md)."""
    target = np.array(sc.reference.targets[0].position)  # type: ignore[union-attr]
    obj = np.array(sc.contact.anchors["f1_tip"])  # type: ignore[union-attr]
    t, x, xd = r.t, r.tip_positions[:, 0], r.tip_velocities[:, 0]
    f = r.contact_force[:, 0]
    tc = metrics.contact_time(t, x, obj, target)
    after = t >= tc if math.isfinite(tc) else np.zeros_like(t, dtype=bool)
    force_overshoot = (
        metrics.force_overshoot_pct(t[after], f[after]) if after.sum() > 1 else math.inf
    )
    return {
        "position_error_pct": metrics.position_error_pct(x, target),
        "velocity_error_pct": _finite(metrics.velocity_error_pct(t, x, xd, obj, target)),
        "contact_force_overshoot_pct": _finite(force_overshoot),
        "contact_time_s": _finite(tc),
        "contact_speed_mm_s": _finite(metrics.contact_speed(t, x, xd, obj, target) * 1e3),
        "peak_speed_mm_s": float(np.linalg.norm(xd, axis=1).max() * 1e3),
        "final_tip_error_mm": float(np.linalg.norm(x[-1] - target) * 1e3),
        "final_distance_to_object_mm": float(np.linalg.norm(x[-1] - obj) * 1e3),
        "final_contact_force_N": float(np.linalg.norm(f[-1])),
        # eqs (10)-(12) act at every distance: the force at t = 0, far from the object
        "initial_distance_to_object_mm": float(np.linalg.norm(x[0] - obj) * 1e3),
        "initial_offset_to_object_mm": ((x[0] - obj) * 1e3).tolist(),
        "initial_contact_force_N": float(np.linalg.norm(f[0])),
        "final_tip_mm": (x[-1] * 1e3).tolist(),
    }


def compute_results(exp: Experiments) -> dict[str, Any]:
    """The metrics of every test, our figures beside the paper's (``paper`` key)."""
    res, sc = exp.results, exp.scenarios
    sine, step = res["sine"], res["step"]
    j = step.joint_names.index(STEP_JOINT)
    e = step.q_ref[:, j] - step.q[:, j]
    final = float(step.q_ref[-1, j])
    sm = metrics.step_metrics(step.t, step.q[:, j], float(step.q[0, j]), final)
    wn = math.sqrt(sc["step"].joint_gains.gains().kp)
    settle_sine = sine.t >= 10.0 / wn  # after the start-up transient (10 time constants)
    noisy, clean = res["noisy"], res["with_impedance"]
    noise = noisy.metadata.get("noise", {})
    out: dict[str, Any] = {
        "test1": {
            "sine": {
                "max_abs_error_rad": float(np.abs(sine.joint_error).max()),
                # null when the run is shorter than the start-up transient
                "max_abs_error_after_transient_rad": (
                    float(np.abs(sine.joint_error[settle_sine]).max())
                    if settle_sine.any()
                    else None
                ),
                "final_abs_error_rad": float(np.abs(sine.joint_error[-1]).max()),
            },
            "step": {
                "joint": STEP_JOINT,
                "amplitude_deg": math.degrees(final),
                **sm.summary(unit="rad"),
                "max_abs_error_rad": float(np.abs(e).max()),
                "closed_form": critically_damped_step_metrics(wn),
            },
        },
        "test2": {
            "with_impedance": _tip_metrics(sc["with_impedance"], clean),
            "without_impedance": _tip_metrics(sc["without_impedance"], res["without_impedance"]),
            "gains": sc["with_impedance"].impedance.as_dict(),
            "object_stiffness_N_per_m": sc["with_impedance"].contact.stiffness,  # type: ignore[union-attr]
        },
        "test3": {
            "snr_db": noise.get("snr_db"),
            "signal_power_N2": noise.get("signal_power"),
            "noise_std_N": math.sqrt(noise["signal_power"] / 10 ** (noise["snr_db"] / 10))
            if noise
            else None,
            "seed": noise.get("seed"),
            "max_tip_deviation_mm": metrics.max_deviation(
                noisy.tip_positions[:, 0], clean.tip_positions[:, 0]
            )
            * 1e3,
            **{
                k: v
                for k, v in _tip_metrics(sc["noisy"], noisy).items()
                if k in ("position_error_pct", "final_tip_error_mm", "final_distance_to_object_mm")
            },
        },
        "wall_s": exp.wall_s,
        "simulated_s": float(sum(r.t[-1] for r in res.values())),
        "paper": PAPER_RESULTS,
    }
    return out


def critically_damped_step_metrics(wn: float) -> dict[str, float]:
    r"""Closed-form metrics of :math:`y = 1 - (1 + \omega_n t)e^{-\omega_n t}`.

    The ideal response of the joint loop (eq. 35 with :math:`\zeta = 1`): solve
    :math:`(1 + u)e^{-u} = 1 - p` for the 10 %, 90 % and 98 % levels.
    """
    from scipy.optimize import brentq

    def level(p: float) -> float:
        return brentq(lambda u: (1 + u) * math.exp(-u) - (1 - p), 0.0, 50.0) / wn

    return {
        "rise_time_s": level(0.9) - level(0.1),
        "settling_time_s": level(0.98),
        "overshoot_pct": 0.0,
    }


def reproduce(
    out_dir: str | Path, *, duration_scale: float = 1.0, figures: bool = True
) -> dict[str, Any]:
    """Run the paper's tests and write ``results.json``, the runs and the figures.

    Args:
        out_dir: Output folder (created).
        duration_scale: Scales every run's duration (1 = the paper's).
        figures: Also write the PNG figures.

    Returns:
        The results dict written to ``results.json``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    exp = run_experiments(duration_scale)
    results = compute_results(exp)
    runs = out / "runs"
    runs.mkdir(exist_ok=True)
    for role, r in exp.results.items():
        r.save_npz(runs / f"{RUNS[role]}.npz")
    if figures:
        from multifinger.paper.figures import write_figures

        results["figures"] = [p.name for p in write_figures(exp, out)]
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    return results
