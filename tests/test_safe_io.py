"""Nothing read from a user's folder runs code or writes outside ``--out`` (issue 16).

Scenario names that would leave ``--out``, crafted (pickled) and damaged
tuning checkpoints, damaged campaign checkpoints, damaged result files, two
runs into one folder, and the temporary files a killed run leaves: each bad
input is one line on stderr, exit code 2, and nothing written.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pickle
import re
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from conftest import paper_test2_toml
from multifinger.cli import main
from multifinger.exceptions import DamagedFileError, OutputLockedError, OutputPathError, SpecError
from multifinger.io_utils import (
    LOCK_NAME,
    check_file_name,
    output_file,
    output_lock,
    remove_stale_temporaries,
)
from multifinger.scenarios import scenario
from multifinger.tuning import TuningError, tune
from multifinger.tuning.ga import CHECKPOINT_NAME, read_checkpoint

SRC = Path(__file__).resolve().parents[1] / "src"


def one_line(capsys, argv: list[str], *needles: str) -> str:
    """Run the CLI in-process; assert exit 2 and one stderr line holding every needle."""
    code = main(argv)
    _out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def files_under(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.is_file())


# ---------------------------------------------------------------- names
BAD_NAMES = {
    "parent": "../../x",
    "subfolder": "sub/x",
    "dotdot": "..",
    "hidden": ".x",
    "double_dot_inside": "a..b",
    "empty": "",
    "space": "a b",
    "backslash": "a\\\\b",
}


@pytest.mark.parametrize("name", list(BAD_NAMES.values()), ids=list(BAD_NAMES))
def test_a_scenario_name_that_is_not_a_plain_file_name_is_refused(
    tmp_path: Path, capsys, name: str
) -> None:
    work = tmp_path / "work"
    work.mkdir()
    sc = work / "sc.toml"
    sc.write_text(paper_test2_toml(name, 0.01), encoding="utf-8")
    out = work / "a" / "b" / "out"
    one_line(capsys, ["simulate", str(sc), "--out", str(out)], "name = ", "names output files")
    assert files_under(tmp_path) == [sc]  # nothing written, inside --out or outside
    assert not (work / "a").exists()


def test_an_absolute_scenario_name_writes_nothing_there(tmp_path: Path, capsys) -> None:
    target = tmp_path / "elsewhere" / "x"
    sc = tmp_path / "sc.toml"
    sc.write_text(paper_test2_toml(str(target), 0.01), encoding="utf-8")
    one_line(capsys, ["simulate", str(sc), "--out", str(tmp_path / "out")], "name = ")
    assert files_under(tmp_path) == [sc]


def test_the_name_rule_accepts_ordinary_names_and_refuses_non_strings() -> None:
    for good in ("paper-test2", "run_1.v2", "A", "x" * 100):
        assert check_file_name(good, "name") == good
    for bad in ("x" * 101, 3, None, "-x", "a/b"):
        with pytest.raises(SpecError, match=r"name = .* is invalid: must be 1-100 letters"):
            check_file_name(bad, "name")
    sc = scenario("paper-test2", {"name": "my-run.2"})
    assert sc.name == "my-run.2"


@pytest.mark.parametrize("name", ["a/b.npz", "/abs.npz", "..", ".hidden.npz", ""])
def test_output_file_keeps_a_name_inside_its_folder(tmp_path: Path, name: str) -> None:
    with pytest.raises(OutputPathError, match="is not a plain file name inside the folder"):
        output_file(tmp_path, name)
    assert output_file(tmp_path, "run.npz") == tmp_path / "run.npz"


# ---------------------------------------------------------------- tuning checkpoints
KW = dict(bounds={n: (0.0, 2.0) for n in ("kf1", "kf2", "kp", "kv")}, population=3, seed=5)
TUNE = ["tune", "--population", "3", "--seed", "5", "--duration", "0.02", "--quiet"]
TUNE += ["--workers", "1", *(f"--bound={n}=0:2" for n in ("kf1", "kf2", "kp", "kv"))]


class _Creates:
    """Unpickling this creates the file ``path`` (what a crafted checkpoint could do)."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self):  # type: ignore[no-untyped-def]
        return (exec, (f"open({self.path!r}, 'w').close()",))


@pytest.mark.parametrize("protocol", [0, pickle.HIGHEST_PROTOCOL])
def test_a_crafted_pickle_checkpoint_is_never_unpickled(
    tmp_path: Path, capsys, protocol: int
) -> None:
    proof = tmp_path / "proof"
    pickle.loads(pickle.dumps(_Creates(proof), protocol=protocol))
    assert proof.exists()  # the crafted file does run code when unpickled
    marker = tmp_path / "marker"
    out = tmp_path / "out"
    (out / "checkpoint").mkdir(parents=True)
    blob = pickle.dumps({"format": "x", "run": _Creates(marker)}, protocol=protocol)
    (out / "checkpoint" / CHECKPOINT_NAME).write_bytes(blob)
    line = one_line(capsys, [*TUNE, "--generations", "1", "--out", str(out), "--resume"])
    assert "checkpoint" in line and CHECKPOINT_NAME in line
    assert not marker.exists()
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint"]


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory) -> Path:
    """A real two-generation tuning checkpoint."""
    folder = tmp_path_factory.mktemp("ckpt")
    tune("paper-test2", generations=2, duration=0.02, checkpoint=folder, **KW)
    return folder / CHECKPOINT_NAME


def test_a_checkpoint_is_arrays_and_json_without_any_pickle(checkpoint: Path) -> None:
    with np.load(checkpoint, allow_pickle=False) as data:
        kinds = {k: data[k].dtype.kind for k in data.files}
    assert "O" not in kinds.values() and kinds["document"] == "U"
    doc = read_checkpoint(checkpoint)
    assert doc["done"] == 2 and doc["config"]["seed"]["shown"] == 5
    assert doc["algorithm"]["random_state"]["bit_generator"] == "PCG64"
    assert len(doc["problem"]["history"]) == 2


def _rewrite(src: Path, dst: Path, edit) -> Path:  # type: ignore[no-untyped-def]
    with np.load(src, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    doc = json.loads(str(arrays["document"]))
    edit(doc, arrays)
    arrays["document"] = np.array(json.dumps(doc))
    dst.parent.mkdir(parents=True, exist_ok=True)
    with open(dst, "wb") as f:
        np.savez(f, **arrays)
    return dst


def _set(path: tuple, value):  # type: ignore[no-untyped-def]
    def edit(doc, arrays):  # type: ignore[no-untyped-def]
        target = doc
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value

    return edit


def _array(name: str, value):  # type: ignore[no-untyped-def]
    def edit(doc, arrays):  # type: ignore[no-untyped-def]
        if value is None:
            del arrays[name]
        else:
            arrays[name] = value

    return edit


DAMAGED_CHECKPOINTS = {
    "done_text": (_set(("done",), "2"), "done = '2' is not a generation count"),
    "history_short": (_set(("problem", "history"), []), "history has 0 entries"),
    "random_state": (
        _set(("algorithm", "random_state"), {"bit_generator": "MT19937"}),
        "not a PCG64 state",
    ),
    "config_missing": (_set(("config",), {}), "config.scenario is missing"),
    "pop_F_shape": (_array("pop_F", np.zeros((3, 2))), "pop_F/pop_CV not (P, 1)"),
    "no_record": (_array("ind_fitness", None), "the record of individuals is missing"),
    "pop_data": (_set(("algorithm", "pop_data"), [1, 2, 3]), "pop_data is not one table"),
    "pop_X_out_of_bounds": (_array("pop_X", np.full((3, 4), 9.0)), "outside the gain bounds"),
}


@pytest.mark.parametrize(
    ("edit", "needle"), list(DAMAGED_CHECKPOINTS.values()), ids=list(DAMAGED_CHECKPOINTS)
)
def test_a_damaged_tuning_checkpoint_is_refused(
    tmp_path: Path, checkpoint: Path, edit, needle: str
) -> None:
    bad = _rewrite(checkpoint, tmp_path / CHECKPOINT_NAME, edit)
    pattern = rf"^damaged checkpoint: {re.escape(str(bad))}: .*{re.escape(needle)}"
    with pytest.raises(DamagedFileError, match=pattern):
        tune("paper-test2", generations=3, duration=0.02, checkpoint=tmp_path, resume=True, **KW)


def test_a_run_interrupted_in_its_first_generation_leaves_nothing_to_resume(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Nothing completed, nothing written: --resume says so, and a new run is the whole run."""
    from multifinger.tuning import evaluate as evaluate_module

    kw = dict(KW, generations=2, duration=0.02)
    whole = tune("paper-test2", **kw)
    real = evaluate_module.evaluate_population

    def interrupted(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise KeyboardInterrupt

    monkeypatch.setattr(evaluate_module, "evaluate_population", interrupted)
    with pytest.raises(KeyboardInterrupt):
        tune("paper-test2", checkpoint=tmp_path, **kw)
    monkeypatch.setattr(evaluate_module, "evaluate_population", real)
    assert not (tmp_path / CHECKPOINT_NAME).exists()
    with pytest.raises(TuningError, match="no checkpoint to resume"):
        tune("paper-test2", checkpoint=tmp_path, resume=True, **kw)
    again = tune("paper-test2", checkpoint=tmp_path, **kw)
    keys = ("best_gains", "best_fitness", "history", "individuals", "evaluations")
    assert {k: getattr(again, k) for k in keys} == {k: getattr(whole, k) for k in keys}


def test_a_damaged_checkpoint_in_the_cli_is_one_line(tmp_path: Path, capsys, checkpoint) -> None:
    out = tmp_path / "out"
    _rewrite(checkpoint, out / "checkpoint" / CHECKPOINT_NAME, _set(("done",), -1))
    before = (out / "checkpoint" / CHECKPOINT_NAME).read_bytes()
    one_line(
        capsys,
        [*TUNE, "--generations", "3", "--out", str(out), "--resume"],
        "multifinger tune: error: damaged checkpoint:",
        "done = -1",
    )
    assert (out / "checkpoint" / CHECKPOINT_NAME).read_bytes() == before  # kept, not rewritten
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint"]


def test_a_checkpoint_that_is_not_json_inside_is_refused(tmp_path: Path) -> None:
    with open(tmp_path / CHECKPOINT_NAME, "wb") as f:
        np.savez(f, document=np.array("{not json"))
    with pytest.raises(DamagedFileError, match="its document is not JSON"):
        tune("paper-test2", generations=1, duration=0.02, checkpoint=tmp_path, resume=True, **KW)
    with open(tmp_path / CHECKPOINT_NAME, "wb") as f:
        np.savez(f, other=np.zeros(3))
    with pytest.raises(TuningError, match="not a multifinger tuning checkpoint"):
        tune("paper-test2", generations=1, duration=0.02, checkpoint=tmp_path, resume=True, **KW)


# ---------------------------------------------------------------- campaign checkpoints
@pytest.fixture(scope="module")
def campaign_checkpoint(tmp_path_factory):  # type: ignore[no-untyped-def]
    from multifinger.robustness.campaign import prepare, run_campaign

    sc = scenario("tripod-hold", {"duration": 0.02})
    campaign = prepare(sc, 2, ["contact.friction=0.6:0.9"])
    folder = tmp_path_factory.mktemp("campaign")
    run_campaign(campaign, checkpoint=folder)
    return campaign, folder / "campaign-checkpoint.json"


def _entries(edit):  # type: ignore[no-untyped-def]
    def apply(state):  # type: ignore[no-untyped-def]
        edit(state["entries"])
        return state

    return apply


DAMAGED_CAMPAIGNS = {
    "entries_list": (lambda s: {**s, "entries": []}, "entries is not a table"),
    "empty_entry": (_entries(lambda e: e.update({"0": {}})), "entry 0 is {}"),
    "entry_text": (_entries(lambda e: e.update({"1": "ok"})), "entry 1 is 'ok'"),
    "case_out_of_range": (_entries(lambda e: e.update({"7": e["0"]})), "entry '7' is not a case"),
    "success_text": (
        _entries(lambda e: e["0"].update(success="yes")),
        "success = 'yes' is of the wrong type",
    ),
    "params_changed": (
        _entries(lambda e: e["1"]["params"].update({"contact.friction": 5.0})),
        "entry 1: params",
    ),
    "status_unknown": (_entries(lambda e: e["0"].update(status="great")), "status = 'great'"),
    "wall_missing": (_entries(lambda e: e["0"].pop("wall_s")), "entry 0 has no wall_s"),
}


@pytest.mark.parametrize(
    ("edit", "needle"), list(DAMAGED_CAMPAIGNS.values()), ids=list(DAMAGED_CAMPAIGNS)
)
def test_a_damaged_campaign_checkpoint_is_refused(
    tmp_path: Path, campaign_checkpoint, edit, needle: str
) -> None:
    from multifinger.robustness.campaign import run_campaign

    campaign, good = campaign_checkpoint
    state = edit(json.loads(good.read_text(encoding="utf-8")))
    bad = tmp_path / good.name
    bad.write_text(json.dumps(state), encoding="utf-8")
    with pytest.raises(DamagedFileError, match=r"^damaged checkpoint: .*") as e:
        run_campaign(campaign, checkpoint=tmp_path, resume=True)
    assert needle in str(e.value)


def test_the_campaign_checkpoint_as_written_resumes(campaign_checkpoint) -> None:
    from multifinger.robustness.campaign import run_campaign

    campaign, good = campaign_checkpoint
    result = run_campaign(campaign, checkpoint=good.parent, resume=True)
    assert result.resumed == 2 and [e["case"] for e in result.entries] == [0, 1]


def test_a_damaged_campaign_checkpoint_in_the_cli_is_one_line(tmp_path: Path, capsys) -> None:
    out, ck = tmp_path / "out", tmp_path / "ck"
    argv = ["robustness", "tripod-hold", "--trials", "1", "--duration", "0.02", "--quiet"]
    argv += ["--workers", "1", "--out", str(out), "--checkpoint", str(ck)]
    assert main(argv) == 0
    path = ck / "campaign-checkpoint.json"
    state = json.loads(path.read_text(encoding="utf-8"))
    state["entries"]["0"] = {}
    path.write_text(json.dumps(state), encoding="utf-8")
    capsys.readouterr()
    one_line(capsys, [*argv, "--resume"], "damaged checkpoint:", "entry 0 is {}")


# ---------------------------------------------------------------- result files
@pytest.fixture(scope="module")
def saved_run(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("run") / "run.npz"
    dataclasses.replace(scenario("tripod-hold"), duration=0.01).run().save_npz(path)
    return path


def _result_with(src: Path, dst: Path, **changes) -> Path:  # type: ignore[no-untyped-def]
    with np.load(src, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    for key, change in changes.items():
        arrays[key] = change(arrays[key]) if callable(change) else change
    np.savez(dst, **arrays)
    return dst


def _meta(**entries):  # type: ignore[no-untyped-def]
    return lambda m: np.array(json.dumps({**json.loads(str(m)), **entries}))


def _unit_off(q: np.ndarray) -> np.ndarray:
    q = q.copy()
    q[2] *= 1.5
    return q


DAMAGED_RESULTS = {
    "metadata_list": (dict(metadata=np.array("[1, 2]")), "metadata is a list"),
    "orientation_text": (dict(metadata=_meta(orientation={"roll": "up"})), "orientation ="),
    "orientation_key": (dict(metadata=_meta(orientation={"spin": 1.0})), "orientation ="),
    "hand_number": (dict(metadata=_meta(hand=3)), "metadata hand = 3 is of the wrong type"),
    "object_radius_text": (
        dict(metadata=_meta(object={"shape": "sphere", "radius": "big", "mass": 0.05})),
        "metadata object = {'shape': 'sphere', 'radius': 'big', 'mass': 0.05} cannot be drawn",
    ),
    "metadata_scenario_list": (dict(metadata=_meta(scenario=["a"])), "metadata scenario ="),
    "reversed_time": (dict(t=lambda t: t[::-1].copy()), "t is not increasing at sample 1"),
    "repeated_time": (dict(t=lambda t: np.r_[t[:2], t[1:-1]]), "t is not increasing at sample 2"),
    "q_shape": (dict(q=lambda q: q[:, :2].copy()), "q has shape"),
    "joint_names_numbers": (dict(joint_names=np.arange(9.0)), "joint_names is not a list"),
    "quaternion_norm": (
        dict(object_quaternion=_unit_off),
        "quaternion at sample 2 has norm",
    ),
}


@pytest.mark.parametrize(
    ("changes", "needle"), list(DAMAGED_RESULTS.values()), ids=list(DAMAGED_RESULTS)
)
def test_view_of_a_damaged_result_is_one_line(
    tmp_path: Path, capsys, saved_run: Path, changes, needle: str
) -> None:
    pytest.importorskip("meshcat")
    bad = _result_with(saved_run, tmp_path / "bad.npz", **changes)
    html = tmp_path / "v.html"
    line = one_line(capsys, ["view", "--result", str(bad), "--html", str(html)], needle)
    assert line.startswith(f"multifinger view: error: damaged result: {bad}: "), line
    assert not html.exists()


def test_the_result_as_written_loads(saved_run: Path) -> None:
    from multifinger.simulation import SimulationResult

    r = SimulationResult.load_npz(saved_run)
    assert r.objects is not None and r.n_samples == 11


# ---------------------------------------------------------------- lock and leftovers
HOLD = textwrap.dedent(
    """
    import sys
    from multifinger.io_utils import output_lock
    with output_lock(sys.argv[1]):
        print("locked", flush=True)
        sys.stdin.read()
    """
)


def _holder(folder: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(folder)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == "locked"
    return proc


def test_a_second_run_into_a_locked_out_is_refused(tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    holder = _holder(out)
    try:
        line = one_line(
            capsys,
            ["simulate", "paper-test2", "--duration", "0.01", "--out", str(out)],
            f"--out {out}: is in use by another multifinger run (process {holder.pid})",
        )
        assert "choose another folder" in line
        one_line(capsys, [*TUNE, "--generations", "1", "--out", str(out)], "is in use")
        assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME]  # no checkpoint, no file
        with pytest.raises(OutputLockedError):
            with output_lock(out):
                pass
    finally:
        holder.communicate("", timeout=30)
    assert not out.exists()  # the holder created it and removed it (empty) at the end
    assert main(["simulate", "paper-test2", "--duration", "0.01", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "paper-test2.csv",
        "paper-test2.npz",
        "summary.json",
    ]  # the lock file is gone once the run ends


def test_a_checkpoint_folder_in_use_is_refused_to_the_cli_and_the_library(
    tmp_path: Path, capsys
) -> None:
    from multifinger.robustness.campaign import prepare, run_campaign

    ck = tmp_path / "ck"
    holder = _holder(ck)
    try:
        argv = ["robustness", "tripod-hold", "--trials", "1", "--duration", "0.02"]
        argv += ["--out", str(tmp_path / "out"), "--checkpoint", str(ck)]
        one_line(capsys, argv, f"--checkpoint {ck}: is in use by another multifinger run")
        with pytest.raises(OutputLockedError, match="is in use"):
            tune("paper-test2", generations=1, duration=0.02, checkpoint=ck, **KW)
        campaign = prepare(scenario("tripod-hold", {"duration": 0.02}), 1)
        with pytest.raises(OutputLockedError, match="is in use"):
            run_campaign(campaign, checkpoint=ck)
        assert sorted(p.name for p in ck.iterdir()) == [LOCK_NAME]
    finally:
        holder.communicate("", timeout=30)
    assert not (tmp_path / "out").exists() and not ck.exists()


KILLED = textwrap.dedent(
    """
    import os, signal, sys
    from pathlib import Path
    from multifinger.io_utils import OutputGroup, output_lock
    out = Path(sys.argv[1])
    with output_lock(out), OutputGroup("--out", create_dirs=True) as group:
        group.path(out / "paper-test2.npz").write_bytes(b"half")
        group.path(out / "checkpoint" / "tuning.ckpt").write_bytes(b"half")
        os.kill(os.getpid(), signal.SIGKILL)
    """
)


def test_the_next_run_removes_what_a_sigkilled_run_left(tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = subprocess.run([sys.executable, "-c", KILLED, str(out)], env=env, timeout=60)
    assert proc.returncode == -signal.SIGKILL
    left = [p.relative_to(out) for p in files_under(out)]
    assert Path(LOCK_NAME) in left and len(left) == 3  # the lock file and two .tmp files
    mine = [out / "notes.tmp", out / ".notes.tmp", out / ".x.12345678.tmp.keep.txt"]
    for p in mine:
        p.write_text("mine", encoding="utf-8")
    assert main(["simulate", "paper-test2", "--duration", "0.01", "--out", str(out)]) == 0
    names = sorted(str(p.relative_to(out)) for p in files_under(out))
    outputs = ["paper-test2.csv", "paper-test2.npz", "summary.json"]
    assert names == sorted([".notes.tmp", ".x.12345678.tmp.keep.txt", "notes.tmp", *outputs])


def test_stale_temporaries_are_only_our_pattern(tmp_path: Path) -> None:
    ours = [tmp_path / ".run.0123abcd.tmp.npz", tmp_path / "sub" / ".tuning.deadbeef.tmp.ckpt"]
    stage = tmp_path / ".stage.89abcdef.tmp"
    keep = [tmp_path / ".run.0123abcd.npz", tmp_path / "run.0123abcd.tmp", tmp_path / "a.tmp"]
    keep.append(tmp_path / "sub" / "deeper" / ".x.0123abcd.tmp")  # two levels down: not ours
    for p in [*ours, *keep, stage / "results.json"]:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("x", encoding="utf-8")
    removed = remove_stale_temporaries(tmp_path)
    assert sorted(removed) == sorted([*ours, stage])
    assert all(p.exists() for p in keep) and not stage.exists()
