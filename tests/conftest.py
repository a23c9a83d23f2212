"""Shared fixtures: hand models built once per session, seeded RNGs."""
# ruff: noqa: E402 (the bytecode switch below comes before the imports it is for)

from __future__ import annotations

import os
import sys

# Bytecode caches, written as Python does by default. Where the environment turns
# them off (PYTHONDONTWRITEBYTECODE=1, as the project's sandboxes do), every run
# compiled the package and pytest rewrote the asserts of every test file again, in
# each worker (~5 s of its start) and in each interpreter the suite starts; cached,
# the later ones read them. They go beside the sources, in the git-ignored
# __pycache__ folders numba's kernel cache uses too. Before the package is imported.
sys.dont_write_bytecode = False

import numpy as np
import pytest
from hypothesis import settings

from multifinger.model import HandModel, allegro_hand
from multifinger.spec import PRESETS, preset

# Property tests draw the same examples on every run and machine: a failure is
# reproducible, and the suite cannot turn red by exploring a new random corner
# (new corners are explored on purpose: HYPOTHESIS_PROFILE=explore).
settings.register_profile("repro", derandomize=True, print_blob=True)
settings.register_profile("explore", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repro"))

PRESET_NAMES = tuple(PRESETS)


def paper_test2_toml(name: str, duration: float) -> str:
    """A scenario file like the paper's Test 2 (fingertip 1 onto the object)."""
    return f"""\
name = "{name}"
hand = "paper"
duration = {duration}

[reference]
type = "tip"
motion = "step"
[[reference.targets]]
tip = "f1_tip"
position = [0.115, 0.1537, -0.025]

[impedance]
kf1 = 1.8089
kf2 = 1.0
kp = 1.0
kv = 1.0

[contact]
model = "linear_spring"
stiffness = 1.0
anchors = {{ f1_tip = [0.118, 0.1527, -0.025] }}
"""


#: The tripod's hand-computed grasp before the built-in scenarios synthesized
#: theirs: every fingertip on the sphere's equator at its finger's heading, the
#: three fingers in the same posture (tripod-hold's q0 until issue 18). Tests
#: that need a grasp symmetric under the hand's 120-degree turns use it, and
#: tests/test_synthesis.py compares the synthesized grasp with it.
TRIPOD_SYMMETRIC_Q0 = (0.981470, 1.050565, 1.031018) * 3


def symmetric_tripod(overrides: dict | None = None):
    """``tripod-hold`` (with ``overrides``) holding the sphere by :data:`TRIPOD_SYMMETRIC_Q0`."""
    import dataclasses

    from multifinger.scenarios import scenario
    from multifinger.scenarios.references import StepReference

    sc = scenario("tripod-hold", overrides)
    return dataclasses.replace(
        sc, q0=TRIPOD_SYMMETRIC_Q0, reference=StepReference(final=TRIPOD_SYMMETRIC_Q0)
    )


#: pinch-hold's hand-computed grasp (the tips on the box's +-x face centres, both fingers
#: in the same posture: mirror images). pinch-hold synthesizes its grasp with the
#: contacts pinned on those faces: the same contact points, other postures.
PINCH_SYMMETRIC_Q0 = (1.051862, 1.054631, 0.995830) * 2


def symmetric_pinch(overrides: dict | None = None):
    """``pinch-hold`` (with ``overrides``) holding the box by :data:`PINCH_SYMMETRIC_Q0`.

    For tests whose truth needs the mirror symmetry (no net twist from the
    fingers' postures): the synthesized grasp's two fingers stand differently.
    """
    import dataclasses

    from multifinger.scenarios import scenario
    from multifinger.scenarios.references import StepReference

    sc = scenario("pinch-hold", overrides)
    return dataclasses.replace(
        sc, q0=PINCH_SYMMETRIC_Q0, reference=StepReference(final=PINCH_SYMMETRIC_Q0)
    )


def cli_error_line(args: list[str], cwd) -> str:
    """Run ``python -m multifinger ARGS`` for real; assert it failed cleanly; its one line.

    Checks exit code 2, nothing on stdout, no traceback and exactly one line on stderr.
    """
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "multifinger", *args],
        capture_output=True,
        text=True,
        timeout=600,  # a hang guard, not a speed bound
        cwd=cwd,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    return lines[0]


@pytest.fixture(scope="session")
def paper_model() -> HandModel:
    return HandModel.from_spec(preset("paper"))


@pytest.fixture(scope="session", params=PRESET_NAMES)
def preset_model(request: pytest.FixtureRequest) -> HandModel:
    return HandModel.from_spec(preset(request.param))


@pytest.fixture(scope="session", params=(*PRESET_NAMES, "allegro"))
def any_model(request: pytest.FixtureRequest) -> HandModel:
    if request.param == "allegro":
        return allegro_hand()
    return HandModel.from_spec(preset(request.param))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


def random_state(model: HandModel, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """Random (q, v, a) inside the joint limits, with O(1) rad/s velocities."""
    lo = model.model.lowerPositionLimit
    hi = model.model.upperPositionLimit
    q = rng.uniform(lo, hi)
    v = rng.uniform(-2.0, 2.0, model.nv)
    a = rng.uniform(-5.0, 5.0, model.nv)
    return q, v, a


def skip_without_chromium() -> bool:
    """True where Chromium is missing on a developer's machine (browser tests skip).

    On CI (``CI=true``, whose .ci/run installs Chromium) a missing browser is
    an error, so the browser tests can never pass by skipping there.
    """
    import os

    from multifinger.viz.browser import find_chromium

    if find_chromium() is not None:
        return False
    if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        raise RuntimeError("CI=true but no Chromium: .ci/run must run scripts/install_chromium.sh")
    return True


#: Marks a test that renders in headless Chromium (see :func:`skip_without_chromium`).
needs_chromium = pytest.mark.skipif(
    skip_without_chromium(),
    reason="no Chromium: run scripts/install_chromium.sh (CI does)",
)


@pytest.fixture(scope="session")
def chromium():
    """One headless Chromium per test process, for every page it renders (a start-up each
    was most of a screenshot's time); the tests that check the CLI's ``--screenshot``
    start their own, as a user's command does."""
    if skip_without_chromium():
        pytest.skip("no Chromium: run scripts/install_chromium.sh (CI does)")
    from multifinger.viz.browser import Chromium

    with Chromium() as browser:
        yield browser


#: Test files in the order pytest-xdist hands them to the workers (``--dist loadfile
#: --no-loadscope-reorder`` in pyproject.toml), the longest first: a long file started
#: last keeps one worker busy while the other idles (xdist's default order, by the
#: number of tests per file, put the screenshots, the examples and the killed
#: processes last). Per-file seconds summed from ``--junitxml``, tests/README.md
#: says how; files not listed follow in name order.
LONGEST_FIRST = (
    "test_viz_screenshots.py",
    "test_viz.py",
    "test_lifecycle.py",
    "test_robustness_campaign.py",
    "test_tuning.py",
    "test_interrupts.py",
    "test_viz_objects.py",
    "test_grasp_loop.py",
    "test_tuning_grasps.py",
    "test_crosscheck_mujoco.py",
    "test_examples.py",
    "test_grasp_allocation.py",
    "test_paper.py",
    "test_cli_simulate.py",
    "test_bad_inputs.py",
    "test_object_kernels.py",
)


def pytest_collection_modifyitems(
    session: pytest.Session, config: pytest.Config, items: list[pytest.Item]
) -> None:
    """Put the longest files first (a stable sort: a file's tests keep their order)."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers",
        "own_process: signals itself (SIGINT/SIGTERM); under pytest-xdist it runs in a forked "
        "child of the worker, since a signal to a worker would end the worker",
    )
    if (
        not hasattr(config, "workerinput")
        and os.environ.get("MULTIFINGER_WARM_KERNELS", "1") != "0"
        and _runs_on_workers(config)
        and _kernel_cache_is_cold()
    ):
        _warm_kernel_cache(config)


def _runs_on_workers(config: pytest.Config) -> bool:
    """Whether this is the whole suite on pytest-xdist workers (``-n auto`` or ``-n N``).

    Not when test files are named (``python -m pytest tests/test_x.py``): those
    compile only their own kernels.
    """
    n = getattr(config.option, "numprocesses", None)
    whole = getattr(config, "args_source", None) is pytest.Config.ArgsSource.TESTPATHS
    return whole and n not in (None, 0, "0") and getattr(config.option, "dist", "no") != "no"


def _kernel_cache_is_cold() -> bool:
    """No numba index file where the package's kernels cache (a fresh clone)."""
    import multifinger

    where = os.environ.get("NUMBA_CACHE_DIR") or os.path.dirname(multifinger.__file__)
    return not any(name.endswith(".nbi") for _, _, names in os.walk(where) for name in names)


def _warm_kernel_cache(config: pytest.Config) -> None:
    """Compile the kernels on both cores before the workers start (tests/warm_kernels.py).

    Without it each worker, and each CLI process a test starts, compiles what it
    meets, the same kernel sometimes in two processes at once. A failure here only
    leaves the compile to the tests (it is reported, the tests then show it).
    """
    import subprocess
    import time

    from warm_kernels import FAMILIES

    script = os.path.join(os.path.dirname(__file__), "warm_kernels.py")
    start = time.perf_counter()
    procs = {
        family: subprocess.Popen(
            [sys.executable, script, family], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        for family in FAMILIES
    }
    failed = [f"{f}: {p.communicate()[1].decode(errors='replace').strip().splitlines()[-1:]}"
              for f, p in procs.items() if p.wait() != 0]  # fmt: skip
    took = time.perf_counter() - start
    say = f"numba's kernel cache was cold: compiled in two processes in {took:.0f} s"
    sys.stderr.write(say + ("; failed: " + "; ".join(failed) if failed else "") + "\n")


#: Wall-time limit of one ``own_process`` test's child [s] (a generous "stops by itself").
OWN_PROCESS_TIMEOUT = 300.0


def _worker_loop_as_main() -> None:
    """Name the xdist worker's loop the program's ``__main__`` (in a forked child only).

    The loop is ``xdist/remote.py`` run as a module body (``__channelexec__``),
    which multifinger's handler takes for a package being imported, where an
    interruption waits (``lifecycle._in_unsafe_code``); in a ``pytest`` process
    of its own the bottom of the stack is pytest's ``__main__``, as in a user's.
    """
    import sys

    frame = sys._getframe()
    while frame is not None:
        if frame.f_code.co_name == "<module>" and frame.f_globals.get("__name__") == (
            "__channelexec__"
        ):
            frame.f_globals["__name__"] = "__main__"
        frame = frame.f_back


def _run_forked(pyfuncitem: pytest.Function) -> str | None:
    """Run the test's body in a forked child of this process; its failure text, None if it passed.

    The child has the worker's imports and the test's fixtures (set up here,
    before the fork; torn down here, after it), so it starts at once, where a
    ``pytest`` process of its own paid ~4 s of imports; whatever the test
    signals reaches the child only. The child reports through a pipe and
    leaves with ``os._exit`` (no teardown, no flush of the worker's buffers).
    """
    import select
    import time
    import traceback

    names = pyfuncitem._fixtureinfo.argnames
    kwargs = {name: pyfuncitem.funcargs[name] for name in names}
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child
        code = 1
        try:
            os.close(read_end)
            _worker_loop_as_main()
            try:
                pyfuncitem.obj(**kwargs)
                message, code = b"", 0
            except BaseException:  # pytest.fail, KeyboardInterrupt: all reported
                message = traceback.format_exc().encode(errors="replace")
            view = memoryview(message)
            while view:
                view = view[os.write(write_end, view) :]
        finally:
            os._exit(code)
    os.close(write_end)
    chunks, deadline = [], time.monotonic() + OWN_PROCESS_TIMEOUT
    try:
        while True:
            ready, _, _ = select.select([read_end], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                os.kill(pid, 9)
                os.waitpid(pid, 0)
                return f"its child was still running after {OWN_PROCESS_TIMEOUT:g} s (killed)"
            chunk = os.read(read_end, 1 << 16)
            if not chunk:
                break
            chunks.append(chunk)
    finally:
        os.close(read_end)
    _, status = os.waitpid(pid, 0)
    message = b"".join(chunks).decode(errors="replace")
    if os.WIFSIGNALED(status):
        return f"its child was ended by signal {os.WTERMSIG(status)}\n{message}"
    if os.WEXITSTATUS(status) != 0:
        return message or f"its child exited with {os.WEXITSTATUS(status)}"
    return None


@pytest.hookimpl(tryfirst=True)
def pytest_pyfunc_call(pyfuncitem: pytest.Function) -> bool | None:
    """Run an ``own_process`` test in a forked child when inside an xdist worker.

    Under ``-n0`` (or without ``fork``) the body runs here, as usual: the
    signals then reach the pytest process itself, which the tests' handlers
    catch.
    """
    if pyfuncitem.get_closest_marker("own_process") is None:
        return None
    if "PYTEST_XDIST_WORKER" not in os.environ or not hasattr(os, "fork"):
        return None  # the body runs here, as usual
    failure = _run_forked(pyfuncitem)
    if failure is not None:
        pytest.fail(f"in its own process:\n{failure[-6000:]}", pytrace=False)
    return True
