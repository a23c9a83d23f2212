"""Ctrl-C or SIGTERM at any moment: one line, exit code 130, nothing written (issue 16, part 4).

Real processes: ``simulate``, ``tune`` and ``robustness`` get SIGINT 0.2, 0.5
and 1.0 s after they start, but not before the interpreter's own start-up
handed over to multifinger (on a loaded machine that alone can exceed 0.2 s)
(while Python imports Pinocchio, pymoo and numba,
builds the parser, warms up, starts the pool), sent to their whole process
group as a terminal's Ctrl-C is (pool workers included), and a second
SIGINT shortly after. In-process: the handler's rules (the first signal
raises, later ones are ignored; an interruption a library swallowed still
stops the commit of outputs).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from multifinger.exceptions import INTERRUPT_EXIT_CODE

pytestmark = pytest.mark.slow

SRC = str(Path(__file__).resolve().parents[1] / "src")

#: Each command, as short as it can be, so that an uninterrupted run would
#: still write its outputs a moment later.
COMMANDS = {
    "simulate": ["simulate", "paper-test2", "--duration", "0.05"],
    "tune": [
        "tune",
        "--generations",
        "1",
        "--population",
        "2",
        "--duration",
        "0.05",
        "--workers",
        "2",
        "--quiet",
    ],
    "robustness": [
        "robustness",
        "tripod-hold",
        "--trials",
        "2",
        "--duration",
        "0.05",
        "--workers",
        "2",
        "--quiet",
    ],
}


def _ours(pid: int) -> bool:
    """Whether process ``pid`` catches SIGTERM: multifinger's handler is in place.

    Before that the interpreter itself starts (``site`` and its ``.pth``
    imports), which no program's code can guard; on a loaded machine that
    alone can take longer than 0.2 s.
    """
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return True  # no /proc (or gone): do not wait
    caught = next(line for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(int(caught.split()[1], 16) >> (signal.SIGTERM - 1) & 1)


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    """``python -m multifinger ARGS`` in a process group of its own (signals reach it and its
    workers only)."""
    return subprocess.Popen(
        [sys.executable, "-m", "multifinger", *args],
        cwd=cwd,
        env={**os.environ, "PYTHONPATH": SRC},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _interrupt(args: list[str], cwd: Path, at: float, second: float | None = 0.2):
    """Start ``python -m multifinger ARGS``; SIGINT its group at ``at`` s (and ``second`` later).

    ``at`` counts from the start, but never before multifinger's first line
    ran (:func:`_ours`).
    """
    start = time.monotonic()
    proc = _start(args, cwd)
    while not _ours(proc.pid) and time.monotonic() - start < 30:
        time.sleep(0.005)
    time.sleep(max(0.0, at - (time.monotonic() - start)))
    os.killpg(proc.pid, signal.SIGINT)
    if second is not None:
        time.sleep(second)
        try:
            os.killpg(proc.pid, signal.SIGINT)
        except ProcessLookupError:  # already gone
            pass
    stdout, stderr = proc.communicate(timeout=60)
    return proc.returncode, stdout, stderr


@pytest.mark.parametrize("at", [0.2, 0.5, 1.0])
@pytest.mark.parametrize("command", list(COMMANDS))
def test_ctrl_c_early_in_a_command_is_one_line_exit_130_and_writes_nothing(
    tmp_path, command, at
) -> None:
    out = tmp_path / "out"
    code, stdout, stderr = _interrupt([*COMMANDS[command], "--out", str(out)], tmp_path, at)
    assert code == INTERRUPT_EXIT_CODE == 130, stderr
    nothing = [f"multifinger {command}: interrupted"]
    if command == "tune":  # the GA started, no generation done: nothing kept either
        started = "multifinger tune: interrupted before the first generation completed; "
        nothing = [nothing, [started + "nothing was written"]]
    else:
        nothing = [nothing]
    kept = ["multifinger tune: interrupted; resume with --resume"]  # after a generation
    lines = stderr.splitlines()
    assert lines in nothing or (command == "tune" and lines == kept), stderr
    assert stdout == ""
    if lines in nothing:
        assert sorted(p.name for p in tmp_path.rglob("*")) == [], "files were written"


@pytest.mark.own_process
def test_sigterm_is_an_interruption_too(tmp_path) -> None:
    out = tmp_path / "out"
    start = time.monotonic()
    proc = subprocess.Popen(
        [sys.executable, "-m", "multifinger", *COMMANDS["simulate"], "--out", str(out)],
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": SRC},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    while not _ours(proc.pid) and time.monotonic() - start < 30:
        time.sleep(0.005)
    time.sleep(max(0.0, 0.5 - (time.monotonic() - start)))
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=60)
    assert (proc.returncode, stdout, stderr) == (130, "", "multifinger simulate: interrupted\n")
    assert not out.exists()


def _signal_self(sig: int = signal.SIGINT) -> None:
    os.kill(os.getpid(), sig)
    for _ in range(100):  # the Python-level handler runs between bytecodes
        time.sleep(0.001)


@pytest.mark.own_process
def test_ctrl_c_raises_once_in_the_block_and_the_handler_is_restored() -> None:
    from multifinger.lifecycle import interrupted, sigterm_as_interrupt

    before = signal.getsignal(signal.SIGINT)
    cleaned = []
    with pytest.raises(KeyboardInterrupt):
        with sigterm_as_interrupt():
            try:
                _signal_self(signal.SIGINT)
                pytest.fail("SIGINT did not interrupt")
            finally:
                _signal_self(signal.SIGINT)  # a second Ctrl-C while cleaning up: ignored
                _signal_self(signal.SIGTERM)  # and a SIGTERM
                assert interrupted()
                cleaned.append(True)
    assert cleaned == [True]
    assert not interrupted()
    assert signal.getsignal(signal.SIGINT) == before


@pytest.mark.own_process
def test_an_interruption_a_library_swallowed_still_commits_nothing(tmp_path) -> None:
    from multifinger.io_utils import OutputGroup, staged_dir
    from multifinger.lifecycle import check_interrupted, interrupted, sigterm_as_interrupt

    target = tmp_path / "out" / "a.txt"
    with pytest.raises(KeyboardInterrupt):
        with sigterm_as_interrupt():
            try:  # what trimesh does around its optional imports
                _signal_self()
            except BaseException:
                pass
            assert interrupted()
            with OutputGroup("--out", create_dirs=True) as group:
                group.write_text(target, "written after the Ctrl-C")
    assert not (tmp_path / "out").exists()  # no file, no temporary, no folder of ours
    with pytest.raises(KeyboardInterrupt):
        with sigterm_as_interrupt():
            try:
                _signal_self()
            except KeyboardInterrupt:
                pass
            with staged_dir(tmp_path / "paper") as stage:
                (stage / "results.json").write_text("{}")
    assert list(tmp_path.iterdir()) == []
    check_interrupted()  # outside the block: nothing pending, no raise


@pytest.mark.own_process
def test_run_command_turns_a_swallowed_interruption_into_130(capsys) -> None:
    from multifinger.cli import run_command
    from multifinger.lifecycle import sigterm_as_interrupt

    def handler() -> int:
        try:
            _signal_self()
        except KeyboardInterrupt:
            pass
        raise TypeError("unsupported operand type(s) for |: 'ExceptionWrapper'")

    with sigterm_as_interrupt():
        code = run_command("simulate", handler)
    assert code == 130
    assert capsys.readouterr().err == "multifinger simulate: interrupted\n"


def test_a_tuning_interrupted_before_its_first_generation_leaves_no_checkpoint(
    tmp_path, monkeypatch
) -> None:
    from multifinger.tuning import evaluate as evaluate_module
    from multifinger.tuning import tune

    def stop(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(evaluate_module, "evaluate_population", stop)
    folder = tmp_path / "deep" / "checkpoint"
    with pytest.raises(KeyboardInterrupt):
        tune(
            "paper-test2",
            generations=2,
            population=2,
            duration=0.05,
            workers=1,
            checkpoint=folder,
            progress=False,
        )
    assert list(tmp_path.iterdir()) == []  # the folders made for it are gone too


def test_ctrl_c_once_the_pool_runs_is_one_line_and_no_worker_traceback(tmp_path) -> None:
    """The terminal's Ctrl-C reaches the workers too: they print nothing, the parent one line."""
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "out"
    args = [*COMMANDS["tune"], "--out", str(out)]
    args[args.index("--generations") + 1] = "200"  # still running when the signal comes
    proc = _start(args, tmp_path)
    end = time.monotonic() + 60
    while time.monotonic() < end and len(psutil.Process(proc.pid).children()) < 2:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    time.sleep(0.1)
    try:  # a second Ctrl-C during the cleanup: nothing more
        os.killpg(proc.pid, signal.SIGINT)
    except ProcessLookupError:  # already gone
        pass
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert stdout == ""
    assert stderr.splitlines() in (
        ["multifinger tune: interrupted; resume with --resume"],
        [
            "multifinger tune: interrupted before the first generation completed; "
            "nothing was written"
        ],
    ), stderr
    if "nothing was written" in stderr:
        assert not out.exists()
    else:  # a generation completed: its checkpoint, no output
        assert sorted(p.name for p in out.rglob("*")) == ["checkpoint", "tuning.ckpt"]


def test_a_campaign_interrupted_before_its_first_runs_leaves_no_checkpoint(
    tmp_path, monkeypatch, capsys
) -> None:
    from multifinger.cli import main
    from multifinger.robustness import campaign as campaign_module

    def stop(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(campaign_module, "run_chunk", stop)
    ckpt = tmp_path / "deep" / "ckpt"
    argv = ["robustness", "tripod-hold", "--trials", "2", "--duration", "0.05", "--workers", "1"]
    argv += ["--quiet", "--checkpoint", str(ckpt), "--out", str(tmp_path / "out")]
    assert main(argv) == 130
    assert capsys.readouterr().err == (
        "multifinger robustness: interrupted before the first runs completed; nothing was written\n"
    )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.own_process
def test_a_real_ctrl_c_still_saves_the_last_completed_generation(tmp_path, monkeypatch) -> None:
    """The commit check refuses outputs after a swallowed Ctrl-C, not the cleanup's checkpoint."""
    from multifinger.lifecycle import sigterm_as_interrupt
    from multifinger.tuning import CHECKPOINT_NAME, tune
    from multifinger.tuning import evaluate as evaluate_module
    from multifinger.tuning.ga import read_checkpoint

    real = evaluate_module.evaluate_population
    calls = {"n": 0}

    def ctrl_c_in_generation_3(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            _signal_self()  # the handler raises KeyboardInterrupt here
        return real(*args, **kwargs)

    monkeypatch.setattr(evaluate_module, "evaluate_population", ctrl_c_in_generation_3)
    with pytest.raises(KeyboardInterrupt), sigterm_as_interrupt():
        tune(
            "paper-test2",
            generations=4,
            population=2,
            duration=0.05,
            workers=1,
            checkpoint=tmp_path / "cut",
            progress=False,
        )
    assert read_checkpoint(tmp_path / "cut" / CHECKPOINT_NAME)["done"] == 2
    assert sorted(p.name for p in (tmp_path / "cut").iterdir()) == [CHECKPOINT_NAME]


# ---------------------------------------------------------------------- SIGTERM's handler
# (from tests/test_lifecycle.py: here all the tests that signal their own process
# share one pytest process, see tests/conftest.py)
def _sigterm_self() -> None:
    _signal_self(signal.SIGTERM)


@pytest.mark.own_process
def test_only_the_first_sigterm_interrupts_and_the_handler_is_restored() -> None:
    from multifinger.lifecycle import sigterm_as_interrupt

    before = signal.getsignal(signal.SIGTERM)
    cleaned = []
    with pytest.raises(KeyboardInterrupt):
        with sigterm_as_interrupt():
            with sigterm_as_interrupt():  # nested: the same handler and state
                try:
                    _sigterm_self()
                    pytest.fail("SIGTERM did not interrupt")
                finally:
                    _sigterm_self()  # a second one, while cleaning up: ignored
                    cleaned.append(True)
    assert cleaned == [True]
    assert signal.getsignal(signal.SIGTERM) == before
    with pytest.raises(KeyboardInterrupt):  # a new block interrupts again
        with sigterm_as_interrupt():
            _sigterm_self()
    assert signal.getsignal(signal.SIGTERM) == before


@pytest.mark.own_process
def test_a_sigterm_in_a_deferred_block_interrupts_at_its_end() -> None:
    from multifinger.lifecycle import interrupts_deferred, sigterm_as_interrupt

    steps = []
    with pytest.raises(KeyboardInterrupt):
        with sigterm_as_interrupt():
            with interrupts_deferred():
                _sigterm_self()
                steps.append("after the signal")
            steps.append("not reached")
    assert steps == ["after the signal"]
    with interrupts_deferred():  # no handler of ours: nothing held
        steps.append("plain")
    assert steps[-1] == "plain"


@pytest.mark.own_process
def test_a_second_sigterm_while_the_interruption_is_reported_is_ignored(
    capsys, monkeypatch
) -> None:
    import builtins

    from multifinger.cli import run_command
    from multifinger.exceptions import MultifingerError

    def handler() -> int:
        try:
            _sigterm_self()
        except KeyboardInterrupt:
            raise MultifingerError("interrupted; resume with --resume") from None
        return 0

    real_print = print

    def print_and_kill(*args, **kwargs):  # the second SIGTERM arrives during the line
        _sigterm_self()
        real_print(*args, **kwargs)

    monkeypatch.setattr(builtins, "print", print_and_kill)
    code = run_command("tune", handler)
    monkeypatch.undo()
    assert code == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        "multifinger tune: error: interrupted; resume with --resume"
    )
