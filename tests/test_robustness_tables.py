"""docs/make_robustness_tables.py: the committed fault table is fresh; the script runs."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest
from scipy.stats import binomtest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def tables():
    spec = importlib.util.spec_from_file_location(
        "make_robustness_tables", ROOT / "docs" / "make_robustness_tables.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop(spec.name, None)


def test_the_committed_table_is_the_committed_data(tables) -> None:
    assert tables.main(["--check"]) == 0
    data = json.loads((ROOT / "docs" / "data" / "robustness_faults.json").read_text())
    assert set(data["scenarios"]) == {"tripod-hold", "trifinger-lift"}
    for block in data["scenarios"].values():
        assert list(block["faults"]) == list(tables.FAULT_KEYS)
        for fault in block["faults"].values():
            for c in fault["cells"].values():
                assert c["cases"] == block["trials"]
                assert c["success_rate"] == pytest.approx(c["successes"] / c["cases"])
                # the interval against scipy's own Wilson score interval
                ci = binomtest(c["successes"], c["cases"]).proportion_ci(method="wilson")
                assert c["success_ci95"] == pytest.approx([ci.low, ci.high], abs=1e-9)
    for name in data["scenarios"]:
        assert (ROOT / "docs" / "figures" / f"robustness_faults_{name}.png").is_file()


@pytest.fixture(scope="module")
def tiny(tables, tmp_path_factory):
    """The script on two faults, two trials of 0.3 s, into a scratch docs folder."""
    docs = tmp_path_factory.mktemp("docs")
    (docs / "robustness.md").write_text(
        f"# t\n\nbefore\n\n{tables.BEGIN}\nOLD-TABLE\n{tables.END}\nafter\n"
    )
    argv = ["--scenarios", "tripod-hold", "--faults", "nominal", "bias-0.5", "--trials", "2"]
    argv += ["--duration", "0.3", "--workers", "1", "--docs", str(docs)]
    assert tables.main([*argv, "--out", str(docs / "out")]) == 0
    return docs


def test_the_script_writes_data_figures_and_the_doc_section(tables, tiny) -> None:
    data = json.loads((tiny / "data" / "robustness_faults.json").read_text())
    block = data["scenarios"]["tripod-hold"]
    assert list(block["faults"]) == ["nominal", "bias-0.5"]
    assert set(block["faults"]["nominal"]["cells"]) == set(tables.COLUMNS)
    assert (tiny / "figures" / "robustness_faults_tripod-hold.png").stat().st_size > 10_000
    text = (tiny / "robustness.md").read_text()
    assert text.startswith("# t\n\nbefore\n\n") and text.endswith(f"{tables.END}\nafter\n")
    assert "| force bias 0.5 N | **" in text and "OLD-TABLE" not in text
    assert tables.main(["--check", "--docs", str(tiny)]) == 0
    (tiny / "robustness.md").write_text(text.replace("| nominal |", "| nominal (edited) |"))
    assert tables.main(["--check", "--docs", str(tiny)]) == 1
    (tiny / "robustness.md").write_text(text)


def test_without_impedance_force_sensor_faults_change_nothing(tiny) -> None:
    """The grasp's hand controller reads the measured force only through the impedance loop.

    With the loop off (and no J^T F feed-forward under a grasp), a biased
    sensor must leave every run bit-identical; the per-trial friction and
    mass are the same draws in both campaigns (the bias components are drawn
    after them).
    """
    runs = {
        name: json.loads((tiny / "out" / "tripod-hold" / f"{name}.json").read_text())["trials"]
        for name in ("nominal", "bias-0.5")
    }
    compared = 0
    for plain, biased in zip(runs["nominal"], runs["bias-0.5"], strict=True):
        assert plain["setting"] == biased["setting"]
        for key in ("contact.friction", "object.mass"):
            assert plain["params"][key] == biased["params"][key]
        assert max(abs(x) for k, x in biased["params"].items() if "force_bias" in k) > 0.01
        if plain["setting"]["impedance"] == "off":
            compared += 1
            for m in ("max_position_error_mm", "max_slip_mm", "min_friction_margin", "success"):
                assert plain[m] == biased[m], m
    assert compared == 4
