"""The suite's own set-up: the cold-cache check that starts tests/warm_kernels.py."""

from __future__ import annotations

from pathlib import Path

import pytest

import conftest


def test_a_cache_folder_without_index_files_is_cold(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert conftest._kernel_cache_is_cold()
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "kernels.f-12.py311.1.nbc").write_bytes(b"")  # data without its index
    assert conftest._kernel_cache_is_cold()
    (tmp_path / "sub" / "kernels.f-12.py311.nbi").write_bytes(b"")
    assert not conftest._kernel_cache_is_cold()


@pytest.mark.parametrize(
    ("numprocesses", "dist", "warm"), [(None, "no", False), (0, "no", False), (2, "loadfile", True)]
)
def test_the_warm_up_runs_only_before_workers(numprocesses, dist, warm) -> None:
    class Option:
        pass

    class Config:
        option = Option()
        args_source = pytest.Config.ArgsSource.TESTPATHS

    Config.option.numprocesses, Config.option.dist = numprocesses, dist
    assert conftest._runs_on_workers(Config()) is warm
    Config.args_source = pytest.Config.ArgsSource.ARGS  # files named: no warm-up
    assert conftest._runs_on_workers(Config()) is False
