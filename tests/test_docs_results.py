"""docs/make_results.py: the committed docs/results.md is what the code reproduces now."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def make_results():
    spec = importlib.util.spec_from_file_location("make_results", ROOT / "docs" / "make_results.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop(spec.name, None)


def test_committed_results_md_is_fresh(make_results, capsys) -> None:
    """The paper's Tests 1-3 rerun; every word equal, every number to its printed digits."""
    code = make_results.main(["--check"])
    assert code == 0, "docs/results.md is stale: python docs/make_results.py\n" + (
        capsys.readouterr().out
    )


def test_the_check_tells_a_changed_number_or_word(make_results) -> None:
    text = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
    assert make_results.differences(text, text) == []
    changed = text.replace("| 0.3366 |", "| 0.3399 |", 1)
    assert changed != text
    assert make_results.differences(changed, text)[0].startswith("line ")
    assert make_results.differences(text.replace("rise time", "rise tme", 1), text)
    # round-off residues (both below 1e-6) are the processor's digits: equal
    assert make_results.differences("error 7.8e-10 %", "error 1.2e-9 %") == []
    assert make_results.differences("error 7.8e-5 %", "error 1.2e-5 %") != []
