"""Real limits: motor torques saturate, joints stop at their ends, impossible setups are refused."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from multifinger.exceptions import SpecError
from multifinger.scenarios import LimitsSpec, loads_scenario, scenario
from multifinger.simulation import PlantLimits

STEP = """
name = "limits"
hand = "paper"
duration = 0.5
q0 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
[reference]
type = "step"
final = {final}
"""


def test_commanded_torque_above_the_limit_is_saturated_and_reported() -> None:
    sc = dataclasses.replace(scenario("paper-test1-step"), duration=0.5)
    sc = dataclasses.replace(sc, limits=LimitsSpec(effort=0.002))  # [N m]
    result = sc.run()
    assert result.tau_command is not None
    assert np.abs(result.tau_command).max() > 0.002  # the controller asks for more
    assert np.abs(result.tau).max() <= 0.002 + 1e-15  # the motors give at most the limit
    assert np.array_equal(result.tau, np.clip(result.tau_command, -0.002, 0.002))
    summary = sc.summary(result)["torque"]
    assert summary["limited"] and 0.0 < summary["saturated_fraction"] < 1.0
    assert summary["max_abs_Nm"] == pytest.approx(0.002)
    # and it changes the physics: the step is slower than the unsaturated one
    free = dataclasses.replace(sc, limits=LimitsSpec(enabled=False)).run()
    assert np.abs(free.joint_error[100]).max() < np.abs(result.joint_error[100]).max()


def test_a_reference_outside_a_joints_range_is_refused_before_simulating() -> None:
    with pytest.raises(SpecError, match=r"reference \(f1_mcp\) = 3.0 .* \[-1.5708, 1.5708\] rad"):
        loads_scenario(STEP.format(final=3.0))
    with pytest.raises(SpecError, match=r"q0 \(f1_mcp\) = 3.0 .* \[-1.5708, 1.5708\]"):
        loads_scenario(STEP.format(final=0.1).replace("q0 = [0.0,", "q0 = [3.0,"))


def test_joint_limits_stop_a_joint_driven_past_its_end() -> None:
    """Allowed to aim at 2 rad, the MCP joint stops at its 1.5708 rad limit (the spring)."""
    text = STEP.format(final=2.0).replace(
        "duration = 0.5", "duration = 0.5\nallow_out_of_limits = true"
    )
    sc = loads_scenario(text)
    result = sc.run()
    upper = sc.build()[0].limits.upper
    assert result.q.max() <= upper.max() + 1e-2  # a compliant stop: < 0.6 deg on impact
    assert result.q[-1, 0] == pytest.approx(upper[0], abs=1e-3)
    unlimited = dataclasses.replace(sc, limits=LimitsSpec(enabled=False)).run()
    t = unlimited.t[-1]  # unlimited, it follows eq. (35)'s closed form past the limit
    assert unlimited.q[-1, 0] == pytest.approx(2.0 - 2.0 * (1 + 10 * t) * np.exp(-10 * t), abs=2e-3)


def test_limit_spring_is_critically_damped_at_the_step_rate() -> None:
    sim, _ = scenario("paper-test2").build()
    lim = PlantLimits.from_model(sim.plant, 1e-3)
    diag = np.diag(sim.plant.mass_matrix(np.zeros(6)))
    omega = np.sqrt(lim.stiffness / diag)
    assert np.allclose(omega, 300.0) and np.allclose(lim.damping / (2 * diag * omega), 1.0)
    assert np.allclose(lim.effort, sim.plant.model.effortLimit)


def test_bad_limits_are_one_clear_error() -> None:
    with pytest.raises(SpecError, match=r"limits.effort = -1"):
        loads_scenario(STEP.format(final=0.1) + "[limits]\neffort = -1.0\n")
    with pytest.raises(SpecError, match=r"duration = 1e-09 .* at least two samples"):
        loads_scenario(STEP.format(final=0.1).replace("duration = 0.5", "duration = 1e-9"))


@pytest.mark.slow
def test_cli_refuses_then_allows_out_of_limits_and_reports_torque(tmp_path) -> None:
    f = tmp_path / "s.toml"
    f.write_text(STEP.format(final=2.0))
    cmd = [sys.executable, "-m", "multifinger", "simulate", str(f), "--out", str(tmp_path / "o")]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1
    assert "outside the joint's range" in done.stderr
    # the run it then allows needs no interpreter of its own: main() in this process
    from multifinger.cli import main

    assert main([*cmd[3:], "--allow-out-of-limits"]) == 0
    torque = json.loads((tmp_path / "o" / "summary.json").read_text())["torque"]
    assert torque["limited"] and torque["max_abs_Nm"] > 0
