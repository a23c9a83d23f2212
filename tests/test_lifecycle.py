"""Worker pools and the Meshcat server die with their parent (issue 10, case 5).

Real processes: ``multifinger tune --workers 2`` and ``multifinger view --live``
are started, killed with SIGTERM or SIGKILL, and their children must be gone
10 s later; an interrupted tuning resumed (here, ``main()``: the checkpoint on
disk is all a resume has) gives the uninterrupted result.
(The in-process rules of the SIGTERM handler are in tests/test_interrupts.py,
with the other tests that signal their own process: one ``pytest -n0`` runs
them all.)
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

psutil = pytest.importorskip("psutil")

SRC = str(Path(__file__).resolve().parents[1] / "src")
TUNE = [
    "tune",
    "--generations",
    "10",
    "--population",
    "6",
    "--duration",
    "0.5",
    "--seed",
    "5",
    "--workers",
    "2",
    "--quiet",
]
COMPARED = ("best_gains", "best_fitness", "history", "individuals", "evaluations")


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": SRC}


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "multifinger", *args],
        cwd=cwd,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for(predicate, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.01)
    return False


def _children(pid: int) -> list:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def _all_gone(procs: list, timeout: float = 10.0) -> bool:
    return _wait_for(
        lambda: not any(p.is_running() and p.status() != psutil.STATUS_ZOMBIE for p in procs),
        timeout,
    )


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> dict:
    """The same tuning uninterrupted, in this process and serial: a pool gives the serial
    run bit for bit (tests/test_tuning.py), without a second interpreter and pool start."""
    from multifinger.cli import main

    out = tmp_path_factory.mktemp("whole")
    serial = [*TUNE[: TUNE.index("--workers")], *TUNE[TUNE.index("--workers") + 2 :]]
    assert main([*serial, "--workers", "1", "--out", str(out)]) == 0
    return json.loads((out / "tuning.json").read_text())


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_killed_tuning_leaves_no_worker_and_resumes_to_the_same_result(
    tmp_path, sig, uninterrupted
) -> None:
    from multifinger.cli import main
    from multifinger.tuning.ga import read_checkpoint

    out = tmp_path / "run"
    proc = _start([*TUNE, "--out", str(out)], tmp_path)
    ckpt = out / "checkpoint" / "tuning.ckpt"

    def saved() -> int:  # generations in the checkpoint (written atomically; 0 at the start)
        try:
            return read_checkpoint(ckpt)["done"]
        except Exception:  # not there yet
            return 0

    # Killed as soon as the first generation is saved: the workers are busy with the
    # next ones (each ~0.05-0.1 s; that the GA was still running is checked below).
    assert _wait_for(lambda: saved() >= 1 and len(_children(proc.pid)) >= 2, 60), proc.stderr
    workers = _children(proc.pid)
    proc.send_signal(sig)
    _stdout, stderr = proc.communicate(timeout=60)
    if sig == signal.SIGTERM:
        assert proc.returncode == 130
        assert stderr.strip().splitlines() == [
            "multifinger tune: interrupted; resume with --resume"
        ]
    else:
        assert proc.returncode == -signal.SIGKILL
    assert _all_gone(workers), [p.pid for p in workers if p.is_running()]
    assert not (out / "tuning.json").exists()
    generations = int(TUNE[TUNE.index("--generations") + 1])
    assert 1 <= saved() < generations  # killed mid-run
    assert main([*TUNE, "--out", str(out), "--resume"]) == 0
    got = json.loads((out / "tuning.json").read_text())
    assert {k: got[k] for k in COMPARED} == {k: uninterrupted[k] for k in COMPARED}


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_killed_live_view_leaves_no_meshcat_server(tmp_path, sig) -> None:
    proc = _start(["view", "paper", "--live", "--max-seconds", "60"], tmp_path)
    assert proc.stdout is not None
    line = proc.stdout.readline()  # "live view: URL ..." once the server runs
    assert "live view: http://" in line, proc.stderr.read() if proc.poll() is not None else line
    servers = [p for p in _children(proc.pid) if "zmqserver" in " ".join(p.cmdline())]
    assert len(servers) == 1
    proc.send_signal(sig)
    _stdout, stderr = proc.communicate(timeout=60)
    if sig == signal.SIGTERM:
        assert proc.returncode == 0, stderr
        assert "Traceback" not in stderr
    assert _all_gone(servers), "the meshcat server outlived its parent"
