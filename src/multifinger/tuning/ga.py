"""Tune a scenario's gain set with pymoo's genetic algorithm (the paper's Section 3.3).

:func:`tune` runs pymoo's single-objective :class:`~pymoo.algorithms.soo.nonconvex.ga.GA`
on a whole-population :class:`GainProblem`: every generation's population is
handed to a runner (this process, local processes, or a Dask cluster) that
calls :func:`~multifinger.tuning.objective.evaluate_objective` (for the
impedance gains and eq. (75), :func:`~multifinger.tuning.evaluate.evaluate_population`).
What is tuned (a :class:`~multifinger.tuning.GainSet`), by which fitness
(``eq75``, ``contact-safety``, ``grasp``, see
:data:`~multifinger.tuning.fitness.FITNESS_FUNCTIONS`) and over which faults
(:mod:`~multifinger.tuning.faults`) comes from the arguments or the
scenario's ``[tuning]`` section. The run is seeded (pymoo keeps its random
generator in the algorithm) and checkpointed after every generation, as
data, never a pickle: the GA's population and the record of every
individual as ``.npz`` arrays (read with ``allow_pickle=False``), the rest
(counters, history, the random generator's state, fingerprints of the
settings) as JSON. A resume rebuilds the GA from them, so an interrupted
run resumed from its checkpoint ends with exactly the result of an
uninterrupted one (``docs/files.md``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import hashlib
import io
import json
import math
import sys
import time
import zipfile
import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pymoo.core.problem import Problem

from multifinger import validation as v
from multifinger.control import (
    NO_IMPEDANCE,
    PAPER_IMPEDANCE_GAINS,
    ImpedanceGains,
)
from multifinger.exceptions import DamagedFileError, MultifingerError, RunInterrupted, SpecError
from multifinger.io_utils import (
    OutputGroup,
    atomic_path,
    atomic_write_bytes,
    atomic_write_text,
    check_output_dir,
    locks_keyword,
)
from multifinger.resource_limits import MAX_POPULATION
from multifinger.scenarios import Scenario
from multifinger.scenarios import scenario as load_named_scenario
from multifinger.tuning.faults import RobustnessSet, robustness_set
from multifinger.tuning.fitness import (
    FITNESS_FUNCTIONS,
    PENALTY,
    FitnessFunction,
    Weights,
    fitness_function,
)
from multifinger.tuning.gain_set import GainSet
from multifinger.tuning.objective import TuningObjective, run_terms
from multifinger.tuning.runners import Runner, SerialRunner, make_runner

#: The paper's GA settings (Section 3.3).
PAPER_GENERATIONS = 80
PAPER_POPULATION = 30
#: File name of the checkpoint inside the checkpoint folder.
CHECKPOINT_NAME = "tuning.ckpt"
#: Version 3: an ``.npz`` of arrays and one JSON document (2 and before: pickles, not read).
CHECKPOINT_FORMAT = "multifinger-tuning-checkpoint/3"
#: Gains scored beside the GA's result in every report ("untuned" references).
REFERENCE_GAINS: dict[str, ImpedanceGains] = {
    "paper": PAPER_IMPEDANCE_GAINS,
    "all_ones": ImpedanceGains(kf1=1.0, kf2=1.0, kp=1.0, kv=1.0),
    "off": NO_IMPEDANCE,
}


class TuningError(MultifingerError):
    """A tuning checkpoint cannot be read or does not match the run asked for."""


class TuningInterrupted(RunInterrupted):
    """The run was interrupted; its last completed generation is checkpointed (if any)."""


class GainProblem(Problem):
    """Whole-population pymoo problem: X (P, n_var) -> F (P, 1) through a runner.

    X holds the values of the objective's gain set, in its key order.

    It also keeps the run's bookkeeping (every individual, the per-generation
    history, counters), which the checkpoint saves beside the GA's state.
    The runner is dropped when pickled (for worker processes).
    """

    def __init__(self, scenario: Scenario, objective: TuningObjective, runner: Runner) -> None:
        super().__init__(
            n_var=objective.gains.n_var,
            n_obj=1,
            xl=np.array(objective.gains.lower, dtype=float),
            xu=np.array(objective.gains.upper, dtype=float),
        )
        self.scenario = scenario
        self.objective = objective
        self.runner: Runner | None = runner
        self.generation = 0  # the generation being evaluated (1-based)
        self.individuals: list[dict[str, Any]] = []
        self.history: list[dict[str, Any]] = []
        self.evaluations = 0
        self.sim_steps = 0
        self.wall_s = 0.0

    def _evaluate(self, x: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        if self.runner is None:
            raise TuningError("the problem has no runner (attach one after loading a checkpoint)")
        x = np.atleast_2d(np.asarray(x, dtype=float))
        fitness, steps = self.runner.evaluate(self.scenario, x, self.objective)
        fitness = np.asarray(fitness, dtype=float).reshape(len(x))
        out["F"] = fitness[:, None]
        self.evaluations += len(x)
        self.sim_steps += int(steps)
        reports = self.objective.gains.report_rows(x, self.scenario)
        for gains, f in zip(reports, fitness):
            self.individuals.append(
                {"generation": self.generation, "gains": gains, "fitness": float(f)}
            )

    def __getstate__(self) -> dict[str, Any]:
        state = dict(super().__getstate__())
        state["runner"] = None  # pools and clients cannot be pickled
        return state


@dataclass
class TuningResult:
    """The outcome of :func:`tune` (JSON via :meth:`to_dict`).

    Attributes:
        scenario: Scenario name.
        duration: Simulated time per evaluation [s].
        space: Tuned gains with bounds (``tuned``), and the impedance gains
            not tuned (``fixed``) when some are.
        generations: Generations run (pymoo counts the initial population as 1).
        population: Population size.
        seed: Random seed.
        weights: The fitness's weights.
        best_gains: The best individual: all four impedance gains by short
            name when the set tunes any, the other tuned fields by dotted path.
        best_fitness: Its fitness.
        history: Per generation: ``generation``, ``evaluations`` (cumulative),
            ``best`` (best so far) and ``mean`` (mean over the surviving population).
        individuals: Every evaluated individual: ``generation``, ``gains``, ``fitness``.
        reference_fitness: Fitness of the scenario's own values and, when the
            set tunes impedance gains, of :data:`REFERENCE_GAINS` (evaluated
            once, not counted below): ``gains``, ``fitness`` and ``terms``
            (the fitness's unweighted terms on the nominal scenario).
        evaluations: GA evaluations.
        sim_steps_total: Control periods simulated over those evaluations.
        wall_s: Wall time of the GA over all sessions (resumes add up) [s].
        runner: How the last session evaluated.
        fitness: The fitness's ``name`` and ``weights``.
        robustness: The robustness set (``name``, applied ``faults``,
            ``skipped``), or None.
        best_terms: The best individual's unweighted terms on the nominal scenario.
    """

    scenario: str
    duration: float
    space: dict[str, Any]
    generations: int
    population: int
    seed: int
    weights: dict[str, float]
    best_gains: dict[str, float]
    best_fitness: float
    history: list[dict[str, Any]]
    individuals: list[dict[str, Any]]
    reference_fitness: dict[str, dict[str, Any]]
    evaluations: int
    sim_steps_total: int
    wall_s: float
    runner: dict[str, Any] = field(default_factory=dict)
    fitness: dict[str, Any] = field(default_factory=dict)
    robustness: dict[str, Any] | None = None
    best_terms: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (``penalty`` documents the penalty base)."""
        d = dataclasses.asdict(self)
        d["penalty"] = PENALTY
        d["evaluations_per_s"] = self.evaluations / self.wall_s if self.wall_s > 0 else None
        return d

    def write_json(self, path: str | Path) -> Path:
        """Write :meth:`to_dict` as JSON."""
        return atomic_write_text(path, json.dumps(self.to_dict(), indent=1) + "\n", "--out")

    def figure(self) -> Any:
        """The convergence plot as a matplotlib Figure (best and mean fitness per generation).

        The fitness of the reference gains are horizontal lines, named in the
        legend, which sits under the axes: no label covers the data.
        """
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        gen = [h["generation"] for h in self.history]
        fig, ax = plt.subplots(figsize=(6.4, 4.6), dpi=110, layout="constrained")
        ax.semilogy(gen, [h["best"] for h in self.history], "o-", ms=3, label="best")
        ax.semilogy(gen, [h["mean"] for h in self.history], "s--", ms=3, label="population mean")
        labels: dict[float, list[str]] = {}
        for name, ref in self.reference_fitness.items():
            labels.setdefault(ref["fitness"], []).append(name)
        for k, (value, names) in enumerate(sorted(labels.items())):
            ax.axhline(
                value,
                lw=1.0,
                ls=":",
                color=f"C{k + 2}",
                label=f"{' = '.join(names)} gains: {value:.4g}",
            )
        ax.set_xlabel("generation")
        name = self.fitness.get("name", "eq75")
        # looked up now: a fitness registered after import has its own label too
        label = FITNESS_FUNCTIONS[name].label if name in FITNESS_FUNCTIONS else f"fitness, {name}"
        if self.robustness is not None:
            label += f", mean over {len(self.robustness['faults'])} faults"
        ax.set_ylabel(label)
        ax.set_title(f"GA on {self.scenario}: population {self.population}, seed {self.seed}")
        ax.grid(True, which="both", lw=0.3)
        fig.legend(loc="outside lower center", ncol=2, fontsize=8, frameon=False)
        return fig

    def plot(self, path: str | Path) -> Path:
        """Write :meth:`figure` as a PNG."""
        import matplotlib.pyplot as plt

        fig = self.figure()
        try:
            with atomic_path(path, "--out") as tmp:
                fig.savefig(tmp)
        finally:
            plt.close(fig)
        return Path(path)

    def write(self, out: str | Path) -> tuple[Path, Path]:
        """Write ``tuning.json`` and ``convergence.png`` into folder ``out`` (both or neither)."""
        folder = Path(out)
        with OutputGroup("--out", create_dirs=True) as group:
            self.write_json(group.path(folder / "tuning.json"))
            self.plot(group.path(folder / "convergence.png"))
        return folder / "tuning.json", folder / "convergence.png"


def _count(value: Any, name: str, low: int) -> int:
    return v.integer(value, name, low)


def resolve_scenario(sc: Scenario | str | Path, duration: float | None = None) -> Scenario:
    """A scenario by name, path or object, with its duration optionally overridden.

    Raises:
        SpecError: For an unknown scenario (from :func:`multifinger.scenarios.scenario`)
            or a duration that is not a positive finite number.
    """
    out = sc if isinstance(sc, Scenario) else load_named_scenario(sc)
    if duration is not None:
        if (
            isinstance(duration, bool)
            or not isinstance(duration, (int, float))
            or not math.isfinite(duration)
            or duration <= 0
        ):
            raise SpecError("duration", duration, "must be a positive finite number [s]")
        out = dataclasses.replace(out, duration=float(duration))
    return out


def _write_atomic(path: Path, state: tuple[dict[str, Any], dict[str, np.ndarray]]) -> None:
    atomic_write_bytes(path, _encode_checkpoint(*state), "--checkpoint")


def _missing_dirs(folder: Path) -> list[Path]:
    """The folders ``folder.mkdir(parents=True)`` would create, outermost first."""
    missing = []
    while not folder.exists() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    return missing[::-1]


def _discard_checkpoint(ckpt: Path, made: list[Path]) -> None:
    """Remove the checkpoint of 0 generations and the (empty) folders made for it."""
    with contextlib.suppress(OSError):
        ckpt.unlink()
    for d in reversed(made):
        with contextlib.suppress(OSError):
            d.rmdir()


class _CheckpointWriter:
    """Writes each generation's checkpoint in a background thread while the next one runs.

    The encoding (JSON and ``.npz``, ~2 ms for the paper's GA) and the write
    (with its fsync, ~2.5 ms) were serial time in which the workers wait.
    One write is in flight at a time: :meth:`put` first waits for the
    previous one (re-raising its error), :meth:`flush` for the last.
    """

    def __init__(self) -> None:
        from concurrent.futures import ThreadPoolExecutor

        self._pool = ThreadPoolExecutor(1, thread_name_prefix="multifinger-checkpoint")
        self._pending: Any = None

    def put(self, path: Path, state: tuple[dict[str, Any], dict[str, np.ndarray]]) -> None:
        """Write a checkpoint ``(document, arrays)`` to ``path`` atomically, in the background."""
        self.flush()
        self._pending = self._pool.submit(_write_atomic, path, state)

    def flush(self) -> None:
        """Wait for the write in flight, if any (its error is raised here)."""
        pending, self._pending = self._pending, None
        if pending is not None:
            pending.result()

    def close(self) -> None:
        """Finish the write in flight and stop the thread."""
        try:
            self.flush()
        finally:
            self._pool.shutdown(wait=True)


def _config(sc: Scenario, objective: TuningObjective, population: int, seed: int) -> dict[str, Any]:
    """What a checkpoint must match to be resumed (compared with ==)."""
    return {
        "scenario": sc,
        "gains": objective.gains,
        "fitness": objective.fitness,
        "robustness": objective.robustness,
        "population": population,
        "seed": seed,
    }


def _show(value: Any) -> Any:
    """A config value as an error message shows it."""
    if isinstance(value, Scenario):
        return f"{value.name} ({value.duration:g} s)"
    if isinstance(value, GainSet):
        return value.describe()
    if isinstance(value, RobustnessSet):
        return value.describe() if value.name == "custom" else value.name
    if isinstance(value, FitnessFunction):
        return repr(value)
    return value


def _canonical(value: Any) -> Any:
    """A JSON form of a config value that two equal values share (for fingerprints).

    Dataclasses by their type and compared fields, fitness functions by their
    type and weights, arrays by dtype, shape and values; floats exactly
    (JSON writes their shortest round-trip text).
    """
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else repr(value)
    if isinstance(value, np.generic):
        return _canonical(value.item())
    if isinstance(value, np.ndarray):
        return {"ndarray": value.dtype.str, "shape": list(value.shape), "values": value.tolist()}
    if isinstance(value, enum.Enum):
        return {"enum": f"{type(value).__module__}.{type(value).__qualname__}", "value": value.name}
    if isinstance(value, Path):
        return str(value)
    kind = f"{type(value).__module__}.{type(value).__qualname__}"
    if isinstance(value, FitnessFunction):
        return {"type": kind, "weights": _canonical(value.weights)}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = {
            f.name: _canonical(getattr(value, f.name))
            for f in dataclasses.fields(value)
            if f.compare
        }
        return {"type": kind, "fields": fields}
    if isinstance(value, Mapping):
        items = [[_canonical(k), _canonical(x)] for k, x in value.items()]
        return {"mapping": sorted(items, key=lambda kv: json.dumps(kv[0], sort_keys=True))}
    if isinstance(value, (list, tuple)):
        return [_canonical(x) for x in value]
    return {"type": kind, "repr": repr(value)}


def _fingerprint(value: Any) -> str:
    """SHA-256 of :func:`_canonical` (what a checkpoint keeps of each setting)."""
    text = json.dumps(_canonical(value), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _plain(value: Any) -> Any:
    """``value`` as JSON types (tuples as lists, numpy scalars as numbers)."""
    return json.loads(
        json.dumps(value, default=lambda x: x.item() if hasattr(x, "item") else str(x))
    )


def _config_record(config: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Each setting's fingerprint and how an error message shows it."""
    return {
        key: {"sha256": _fingerprint(value), "shown": _plain(_show(value))}
        for key, value in config.items()
    }


#: Per-individual arrays of the GA's population in a checkpoint (pymoo's names).
_POP_ARRAYS = ("X", "F", "G", "H", "CV")
#: What pymoo may have evaluated of an individual.
_EVALUATED = ("F", "G", "H")


def _scalar(x: Any) -> Any:
    return x.item() if isinstance(x, np.generic) else x


class _RecordArrays:
    """The record of every individual as arrays, extended by the rows added since last time.

    The record only grows (one generation's rows at a time), so each
    checkpoint converts only the new rows (converting all 2400 of the
    paper's GA every generation took ~10 ms).
    """

    def __init__(self) -> None:
        self._reset()

    def _reset(self) -> None:
        self.names: list[str] | None = None
        self.count = 0
        self.parts: dict[str, list[np.ndarray]] = {"generation": [], "gains": [], "fitness": []}

    def arrays(self, individuals: list[dict[str, Any]]) -> tuple[list[str], dict[str, np.ndarray]]:
        """Gain names and ``ind_generation``, ``ind_gains``, ``ind_fitness`` of ``individuals``."""
        if len(individuals) < self.count:  # not the record seen so far: start again
            self._reset()
        new = individuals[self.count :]
        if new:
            if self.names is None:
                self.names = list(new[0]["gains"])
            names = self.names
            for row in new:
                if list(row["gains"]) != names:  # one gain set: the same names for all
                    raise TuningError("the record of individuals mixes gain names (a bug)")
            self.parts["generation"].append(
                np.array([r["generation"] for r in new], dtype=np.int64)
            )
            gains = np.array([[r["gains"][n] for n in names] for r in new], dtype=float)
            self.parts["gains"].append(gains.reshape(len(new), len(names)))
            self.parts["fitness"].append(np.array([r["fitness"] for r in new], dtype=float))
            self.count = len(individuals)
        names = self.names or []
        empty = {
            "generation": np.zeros(0, dtype=np.int64),
            "gains": np.zeros((0, len(names))),
            "fitness": np.zeros(0),
        }
        out = {
            f"ind_{k}": np.concatenate(parts) if parts else empty[k]
            for k, parts in self.parts.items()
        }
        return names, out


def _checkpoint_state(
    config: dict[str, dict[str, Any]],
    algorithm: Any,
    problem: GainProblem,
    done: int,
    record: _RecordArrays | None = None,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The checkpoint of a GA after ``done`` generations: its JSON document and arrays.

    Arrays: the population's ``pop_X``, ``pop_F``, ``pop_G``, ``pop_H``,
    ``pop_CV`` and the record of every individual, ``ind_generation``,
    ``ind_gains`` (one column per reported gain) and ``ind_fitness``. Both
    are copies: the GA may go on while they are written
    (:func:`_encode_checkpoint`).
    """
    arrays: dict[str, np.ndarray] = {}
    pop = algorithm.pop if done else None
    data: list[dict[str, Any]] = []
    evaluated: list[list[str]] = []
    if pop is not None:
        for name in _POP_ARRAYS:
            rows = [np.asarray(getattr(ind, name), dtype=float) for ind in pop]
            arrays[f"pop_{name}"] = np.array(rows, dtype=float).reshape(len(pop), -1)
        data = [{k: _scalar(x) for k, x in ind.data.items()} for ind in pop]
        evaluated = [sorted(ind.evaluated) for ind in pop]
    gain_names, ind = (record or _RecordArrays()).arrays(problem.individuals)
    arrays.update(ind)
    document = {
        "format": CHECKPOINT_FORMAT,
        "config": config,  # from _config_record
        "done": done,
        "problem": {
            "generation": problem.generation,
            "evaluations": problem.evaluations,
            "sim_steps": problem.sim_steps,
            "wall_s": problem.wall_s,
            "history": [dict(h) for h in problem.history],
            "gain_names": gain_names,
        },
        "algorithm": {
            "n_iter": algorithm.n_iter if done else None,
            "n_eval": algorithm.evaluator.n_eval,
            "random_state": _plain(algorithm.random_state.bit_generator.state),
            "pop_data": data,
            "pop_evaluated": evaluated,
        },
    }
    return document, arrays


def _encode_checkpoint(document: dict[str, Any], arrays: dict[str, np.ndarray]) -> bytes:
    """The ``.npz`` bytes of a checkpoint: ``arrays`` and the JSON text as ``document``."""
    buffer = io.BytesIO()
    np.savez(buffer, document=np.array(json.dumps(document)), **arrays)
    return buffer.getvalue()


@dataclass(frozen=True)
class _Checkpoint:
    """A checked checkpoint: its JSON document and its arrays."""

    document: dict[str, Any]
    arrays: dict[str, np.ndarray]

    @property
    def done(self) -> int:
        return int(self.document["done"])

    @property
    def config(self) -> dict[str, dict[str, Any]]:
        return self.document["config"]


def _damaged(path: Path, reason: str) -> DamagedFileError:
    return DamagedFileError(
        "checkpoint", str(path), f"{reason}; start a new run in another --checkpoint folder"
    )


def _need(cond: bool, path: Path, reason: str) -> None:
    if not cond:
        raise _damaged(path, reason)


def _is_int(x: Any, low: int = 0) -> bool:
    return isinstance(x, int) and not isinstance(x, bool) and x >= low


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """The JSON document of a tuning checkpoint (``done``, ``config``, ...), checked.

    Nothing in the file is unpickled: it is read as an ``.npz`` with
    ``allow_pickle=False``.

    Raises:
        TuningError: If the file is missing, not a tuning checkpoint (a
            pickle of an older multifinger is refused unread) or of another version.
        DamagedFileError: If its content is not what :func:`tune` writes.
    """
    return _load_checkpoint(Path(path)).document


def _load_checkpoint(path: Path) -> _Checkpoint:
    try:
        with open(path, "rb") as f:
            head = f.read(4)
    except FileNotFoundError:
        raise TuningError(
            f"{path}: no checkpoint to resume; run without --resume to start a new tuning"
        ) from None
    except OSError as e:
        raise TuningError(f"{path}: not a readable tuning checkpoint ({e.strerror or e})") from None
    if head[:1] == b"\x80":  # a pickle (protocol 2+): checkpoints of multifinger before format 3
        raise TuningError(
            f"{path}: a pickled checkpoint (of an older multifinger); it is not read, since "
            "unpickling can run code: start a new run in another --checkpoint folder"
        )
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k]) for k in data.files}
    except (ValueError, OSError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as e:
        reason = " ".join(str(e).split()) or type(e).__name__
        raise TuningError(f"{path}: not a readable tuning checkpoint ({reason})") from None
    text = arrays.pop("document", None)
    if text is None or text.shape != () or text.dtype.kind != "U":
        raise TuningError(f"{path}: not a multifinger tuning checkpoint")
    try:
        document = json.loads(str(text))
    except ValueError as e:
        raise _damaged(path, f"its document is not JSON ({e})") from None
    fmt = document.get("format") if isinstance(document, dict) else None
    if not (isinstance(fmt, str) and fmt.startswith("multifinger-tuning-checkpoint/")):
        raise TuningError(f"{path}: not a multifinger tuning checkpoint")
    if fmt != CHECKPOINT_FORMAT:
        raise TuningError(
            f"{path}: a tuning checkpoint of another multifinger version ({fmt}, this one "
            f"reads {CHECKPOINT_FORMAT}); start a new run in another --checkpoint folder"
        )
    _check_document(document, arrays, path)
    return _Checkpoint(document, arrays)


def _check_document(doc: dict[str, Any], arrays: dict[str, np.ndarray], path: Path) -> None:
    """Raise :class:`DamagedFileError` unless ``doc`` and ``arrays`` are as written."""
    done: Any = doc.get("done")
    _need(_is_int(done), path, f"done = {done!r} is not a generation count")
    config: Any = doc.get("config")
    _need(isinstance(config, dict), path, "config is not a table")
    for key in ("scenario", "gains", "fitness", "robustness", "population", "seed"):
        entry = config.get(key)
        _need(
            isinstance(entry, dict) and isinstance(entry.get("sha256"), str) and "shown" in entry,
            path,
            f"config.{key} is missing or not a fingerprint",
        )
    prob: Any = doc.get("problem")
    algo: Any = doc.get("algorithm")
    _need(isinstance(prob, dict) and isinstance(algo, dict), path, "problem/algorithm missing")
    for key in ("generation", "evaluations", "sim_steps"):
        _need(_is_int(prob.get(key)), path, f"problem.{key} = {prob.get(key)!r} is not a count")
    _need(_is_number(prob.get("wall_s")), path, "problem.wall_s is not a number")
    history: Any = prob.get("history")
    _need(
        isinstance(history, list) and len(history) == done,
        path,
        f"history has {len(history) if isinstance(history, list) else 'no'} entries, not "
        f"done = {done}",
    )
    for k, h in enumerate(history):
        _need(
            isinstance(h, dict)
            and _is_int(h.get("generation"), 1)
            and _is_int(h.get("evaluations"))
            and _is_number(h.get("best"))
            and _is_number(h.get("mean")),
            path,
            f"history[{k}] is not a generation's record",
        )
    names: Any = prob.get("gain_names")
    _need(
        isinstance(names, list) and all(isinstance(n, str) for n in names),
        path,
        "problem.gain_names is not a list of names",
    )
    gen: Any = arrays.get("ind_generation")
    gains: Any = arrays.get("ind_gains")
    fit: Any = arrays.get("ind_fitness")
    _need(
        gen is not None and gains is not None and fit is not None,
        path,
        "the record of individuals is missing",
    )
    n = len(fit) if fit.ndim == 1 else -1
    _need(
        gen.shape == (n,) and gen.dtype.kind in "iu" and fit.dtype.kind == "f",
        path,
        f"ind_generation {gen.shape} and ind_fitness {fit.shape} differ",
    )
    _need(
        gains.shape == (n, len(names)) and gains.dtype.kind == "f",
        path,
        f"ind_gains has shape {gains.shape}, expected {(n, len(names))}",
    )
    _need(
        n == prob["evaluations"], path, f"{n} individuals recorded, {prob['evaluations']} evaluated"
    )
    state: Any = algo.get("random_state")
    _need(
        isinstance(state, dict)
        and state.get("bit_generator") == "PCG64"
        and isinstance(state.get("state"), dict)
        and all(_is_int(state["state"].get(k)) for k in ("state", "inc")),
        path,
        "algorithm.random_state is not a PCG64 state",
    )
    _need(_is_int(algo.get("n_eval")), path, "algorithm.n_eval is not a count")
    if done == 0:
        return
    _need(
        algo.get("n_iter") == done + 1,
        path,
        f"algorithm.n_iter = {algo.get('n_iter')!r}, expected done + 1 = {done + 1}",
    )
    pop: dict[str, Any] = {name: arrays.get(f"pop_{name}") for name in _POP_ARRAYS}
    x = pop["X"]
    _need(x is not None and x.ndim == 2 and len(x) > 0, path, "the population (pop_X) is missing")
    size = len(x)
    for name, arr in pop.items():
        _need(
            arr is not None and arr.ndim == 2 and len(arr) == size and arr.dtype.kind == "f",
            path,
            f"pop_{name} is missing or not one row per individual",
        )
    _need(pop["F"].shape[1] == 1 and pop["CV"].shape[1] == 1, path, "pop_F/pop_CV not (P, 1)")
    data: Any = algo.get("pop_data")
    evaluated: Any = algo.get("pop_evaluated")
    _need(
        isinstance(data, list) and len(data) == size and all(isinstance(d, dict) for d in data),
        path,
        "algorithm.pop_data is not one table per individual",
    )
    _need(
        isinstance(evaluated, list)
        and len(evaluated) == size
        and all(isinstance(e, list) and set(e) <= set(_EVALUATED) for e in evaluated),
        path,
        "algorithm.pop_evaluated is not one list of F, G, H per individual",
    )


def _restore(ckpt: _Checkpoint, algorithm: Any, problem: GainProblem, path: Path) -> None:
    """Set a freshly set-up GA and its problem to the state saved in ``ckpt``."""
    from pymoo.core.individual import Individual
    from pymoo.core.population import Population
    from pymoo.util.optimum import filter_optimum

    doc, arrays = ckpt.document, ckpt.arrays
    prob, algo = doc["problem"], doc["algorithm"]
    if "pop_X" in arrays and arrays["pop_X"].shape[1] != problem.n_var:
        raise _damaged(path, f"pop_X has {arrays['pop_X'].shape[1]} gains, not {problem.n_var}")
    problem.generation = prob["generation"]
    problem.evaluations = prob["evaluations"]
    problem.sim_steps = prob["sim_steps"]
    problem.wall_s = float(prob["wall_s"])
    problem.history = list(prob["history"])
    names = prob["gain_names"]
    problem.individuals = [
        {
            "generation": int(g),
            "gains": dict(zip(names, (float(x) for x in row))),
            "fitness": float(f),
        }
        for g, row, f in zip(arrays["ind_generation"], arrays["ind_gains"], arrays["ind_fitness"])
    ]
    try:
        algorithm.random_state.bit_generator.state = algo["random_state"]
    except (TypeError, ValueError, KeyError) as e:
        raise _damaged(path, f"algorithm.random_state is refused ({e})") from None
    algorithm.evaluator.n_eval = algo["n_eval"]
    if ckpt.done == 0:
        return
    x = arrays["pop_X"]
    low, high = np.asarray(problem.xl, dtype=float), np.asarray(problem.xu, dtype=float)
    if not (np.all(np.isfinite(x)) and np.all(x >= low) and np.all(x <= high)):
        raise _damaged(path, "pop_X holds values outside the gain bounds (or not finite)")
    if not np.all(np.isfinite(arrays["pop_F"])):
        raise _damaged(path, "pop_F is not finite")
    individuals = []
    for i in range(len(x)):
        ind = Individual(**{name: arrays[f"pop_{name}"][i].copy() for name in _POP_ARRAYS})
        ind.evaluated = set(algo["pop_evaluated"][i])
        ind.data = dict(algo["pop_data"][i])
        individuals.append(ind)
    algorithm.pop = Population.create(*individuals)
    algorithm.opt = filter_optimum(algorithm.pop, least_infeasible=True)
    algorithm.n_iter = algo["n_iter"]
    algorithm.is_initialized = True
    algorithm.start_time = time.time()


def _check_same(saved: dict[str, Any], wanted: dict[str, Any], path: Path) -> None:
    """Refuse a resume whose settings' fingerprints differ from the checkpoint's."""
    for key, value in wanted.items():
        entry = saved[key]
        if entry["sha256"] != _fingerprint(value):
            show_old, show_new = entry["shown"], _plain(_show(value))
            if show_old == show_new:
                show_old, show_new = "<another scenario>", "<this scenario>"
            raise SpecError(
                key,
                show_new,
                f"the checkpoint {path} was written with {key} = {show_old}; resume with the "
                "same settings, or use another --checkpoint folder",
            )


def reference_points(sc: Scenario, gains: GainSet) -> dict[str, tuple[Scenario, np.ndarray]]:
    """Name -> (scenario, values) of the references scored beside the GA's result.

    ``scenario``: the scenario's own values. When the set tunes impedance
    gains, each of :data:`REFERENCE_GAINS` too: the scenario with those four
    impedance gains (tuned or not) and its own values of the other fields.
    """
    out = {"scenario": (sc, gains.values(sc))}
    if gains.tunes_impedance:
        for name, g in REFERENCE_GAINS.items():
            ref = dataclasses.replace(sc, impedance=g)
            out[name] = (ref, gains.values(ref))
    return out


def reference_fitness(
    sc: Scenario,
    objective: TuningObjective | Weights | None = None,
    runner: Runner | None = None,
    *,
    terms: bool = False,
) -> dict[str, dict[str, Any]]:
    """Fitness of the references of :func:`reference_points` (the scenario's own values ...).

    Args:
        sc: The scenario.
        objective: What is minimised; eq. (75)'s weights (or None, the
            paper's) mean the four impedance gains scored by eq. (75).
        runner: Where to evaluate (default this process).
        terms: Also record each reference's unweighted terms (one more run each).

    Returns:
        Name -> ``{"gains", "fitness"}`` (and ``"terms"``).
    """
    if not isinstance(objective, TuningObjective):
        objective = TuningObjective(GainSet.create(sc), fitness_function("eq75", objective))
    run = runner or SerialRunner()
    out: dict[str, dict[str, Any]] = {}
    for name, (ref, x) in reference_points(sc, objective.gains).items():
        fitness, _ = run.evaluate(ref, x[None], objective)
        entry: dict[str, Any] = {
            "gains": objective.gains.report(x, ref),
            "fitness": float(np.asarray(fitness)[0]),
        }
        if terms:
            entry["terms"] = run_terms(ref, x, objective)
        out[name] = entry
    return out


def resolve_objective(
    sc: Scenario,
    gains: Iterable[str] | None = None,
    bounds: Mapping[str, Any] | None = None,
    fitness: str | FitnessFunction | None = None,
    weights: Weights | Mapping[str, float] | None = None,
    robustness: str | Sequence[Any] | RobustnessSet | None = None,
) -> TuningObjective:
    """The objective of a tuning: the arguments given, else the scenario's ``[tuning]``.

    Raises:
        SpecError: As :func:`tune`.
    """
    section = sc.tuning
    if fitness is None:
        fitness = section.fitness if section is not None else "eq75"
        if weights is None and section is not None and section.weights:
            weights = dict(section.weights)
    if robustness is None and section is not None:
        robustness = section.robustness_set
    fn = fitness_function(fitness, weights)
    fn.check(sc)  # fail early on a scenario the fitness cannot score
    gain_set = GainSet.create(sc, gains, bounds)
    return TuningObjective(gain_set, fn, robustness_set(robustness, sc))


@locks_keyword("checkpoint", "--checkpoint")
def tune(
    scenario: Scenario | str | Path = "paper-test2",
    *,
    gains: Iterable[str] | None = None,
    bounds: Mapping[str, Any] | None = None,
    fitness: str | FitnessFunction | None = None,
    weights: Weights | Mapping[str, float] | None = None,
    robustness: str | Sequence[Any] | RobustnessSet | None = None,
    generations: int = PAPER_GENERATIONS,
    population: int = PAPER_POPULATION,
    seed: int = 0,
    duration: float | None = None,
    workers: int = 1,
    scheduler: Any = None,
    runner: Runner | None = None,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    progress: bool = False,
) -> TuningResult:
    """Tune a scenario's gain set with pymoo's GA (the paper's Section 3.3).

    Every setting left None comes from the scenario's ``[tuning]`` section,
    else from the default: the four impedance gains, eq. (75), no faults.

    Args:
        scenario: Scenario object, built-in name or TOML path (default Test 2).
        gains: Gains to tune: ``kf1, kf2, kp, kv`` (the impedance gains),
            dotted scenario fields (``grasp.kp``) or aliases (see
            :class:`~multifinger.tuning.GainSet`); the other fields stay at
            the scenario's values.
        bounds: Name -> (low, high) overriding the declared bounds or the
            defaults ([0, 50] for the impedance gains; other fields have none).
        fitness: A registered fitness name (``eq75``, ``contact-safety``,
            ``grasp``) or instance.
        weights: The fitness's weights (its weights dataclass or a mapping;
            default its defaults, eq. (75): the paper's).
        robustness: A robustness set to average over: a built-in name
            (``faults``, ``object``, ``sensors``) or a list of override mappings.
        generations: Generations, >= 1 (pymoo counts the random initial
            population as generation 1; the paper: 80).
        population: Population size, >= 2 (the paper: 30).
        seed: Random seed, >= 0: the same seed gives the same run.
        duration: Override the scenario's simulated time [s] (default the
            ``[tuning]`` section's, else the scenario's).
        workers: Local processes (> 1: a process pool), or with ``scheduler``
            the chunks per generation.
        scheduler: Dask scheduler address (``tcp://host:port``) or a client.
        runner: An explicit runner (overrides ``workers`` and ``scheduler``;
            not closed here).
        checkpoint: Folder for ``tuning.ckpt`` (written after every
            generation and on KeyboardInterrupt); None: no checkpoint. The
            folder is locked while the call runs (``docs/files.md``).
        resume: Continue the checkpoint in ``checkpoint`` (same scenario,
            gains, bounds, fitness, weights, robustness set, population and
            seed; ``generations`` may grow).
        progress: Show a tqdm bar on stderr (generation, best, evaluations/s).

    Returns:
        The :class:`TuningResult`.

    Raises:
        SpecError: Bad gain names, bounds, fitness or weights, robustness set,
            counts, duration, unknown scenario, a fitness that cannot score
            the scenario, or a checkpoint written for other settings.
        TuningError: A missing (with ``resume``) or unreadable checkpoint.
        DamagedFileError: A checkpoint whose content is not what was written.
        OutputLockedError: If another run holds the checkpoint folder.
        KeyboardInterrupt: Re-raised after the checkpoint is saved (an
            interruption before the first generation completed leaves no
            checkpoint, and removes the folders made for it).
    """
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.termination.max_gen import MaximumGenerationTermination
    from tqdm import tqdm

    sc = resolve_scenario(scenario)
    section = sc.tuning
    if duration is None and section is not None:
        duration = section.duration
    sc = resolve_scenario(sc, duration)
    objective = resolve_objective(sc, gains, bounds, fitness, weights, robustness)
    generations = _count(generations, "generations", 1)
    population = v.integer(
        population,
        "population",
        2,
        maximum=MAX_POPULATION,
        valid=f"must be an integer in [2, {MAX_POPULATION}] (each individual is simulated "
        "every generation)",
    )
    seed = _count(seed, "seed", 0)
    config = _config(sc, objective, population, seed)

    ckpt: Path | None = None
    if checkpoint is not None:
        folder = Path(checkpoint)
        ckpt = folder / CHECKPOINT_NAME
        if not resume and ckpt.exists():
            raise SpecError(
                "checkpoint",
                str(folder),
                f"already holds a checkpoint ({CHECKPOINT_NAME}): pass --resume to continue "
                "it, or choose another folder",
            )
        if not resume:
            check_output_dir(folder, "--checkpoint")
    elif resume:
        raise SpecError("checkpoint", None, "--resume needs the checkpoint folder")

    own_runner = runner is None
    made: list[Path] = []  # folders made for the checkpoint
    done = 0
    run = runner if runner is not None else make_runner(workers, scheduler)
    try:
        if objective.gains.impedance_only:  # forked workers inherit the prepared evaluation
            from multifinger.tuning.evaluate import warm_up

            warm_up(sc, objective.fitness)
        run.attach()  # an unreachable cluster fails here, before any file is made
        if ckpt is not None and not resume:
            made = _missing_dirs(ckpt.parent)
            ckpt.parent.mkdir(parents=True, exist_ok=True)
        problem = GainProblem(sc, objective, run)
        algorithm = GA(pop_size=population, n_offsprings=population, eliminate_duplicates=True)
        algorithm.setup(
            problem,
            termination=MaximumGenerationTermination(generations),
            seed=seed,
            verbose=False,
        )
        done = 0
        if resume:
            assert ckpt is not None
            saved = _load_checkpoint(ckpt)
            _check_same(saved.config, config, ckpt)
            done = saved.done
            if generations < done:
                raise SpecError(
                    "generations",
                    generations,
                    f"must be >= {done}: the checkpoint {ckpt} already holds {done} generations",
                )
            _restore(saved, algorithm, problem, ckpt)
        algorithm.termination = MaximumGenerationTermination(generations)
        if done:
            algorithm.termination.update(algorithm)

        settings, record = _config_record(config), _RecordArrays()

        def snapshot() -> tuple[dict[str, Any], dict[str, np.ndarray]]:
            return _checkpoint_state(settings, algorithm, problem, done, record)

        state = snapshot() if ckpt is not None else None
        if ckpt is not None and state is not None and not resume:
            _write_atomic(ckpt, state)
        started, evals0 = time.perf_counter(), problem.evaluations
        wall0 = problem.wall_s
        bar = tqdm(
            total=generations,
            initial=done,
            desc=f"tune {sc.name}",
            unit="gen",
            file=sys.stderr,
            disable=not progress,
            dynamic_ncols=True,
        )
        writer = _CheckpointWriter()
        try:
            with bar:
                while done < generations:
                    problem.generation = done + 1
                    algorithm.next()
                    done += 1
                    pop_f = algorithm.pop.get("F")[:, 0]
                    best = float(algorithm.opt.get("F")[:, 0].min())
                    problem.history.append(
                        {
                            "generation": done,
                            "evaluations": problem.evaluations,
                            "best": best,
                            "mean": float(np.mean(pop_f)),
                        }
                    )
                    elapsed = time.perf_counter() - started
                    problem.wall_s = wall0 + elapsed
                    if ckpt is not None:
                        state = snapshot()
                        writer.put(ckpt, state)
                    rate = (problem.evaluations - evals0) / elapsed if elapsed > 0 else 0.0
                    bar.set_postfix(best=f"{best:.5g}", evals_per_s=f"{rate:.1f}", refresh=False)
                    bar.update(1)
            writer.close()
        except KeyboardInterrupt:
            with contextlib.suppress(Exception):
                writer.close()  # a failed write is replaced by the one below
            if ckpt is not None and state is not None and (done or resume):
                _write_atomic(ckpt, state)  # the last completed generation
            raise
        finally:
            with contextlib.suppress(Exception):
                writer.close()
        opt = algorithm.opt[0]
        best_x = np.asarray(opt.X, dtype=float)
        refs = reference_fitness(sc, objective, terms=True)
        return TuningResult(
            scenario=sc.name,
            duration=sc.duration,
            space=objective.gains.as_dict(sc),
            generations=done,
            population=population,
            seed=seed,
            weights=objective.fitness.weights.as_dict(),
            best_gains=objective.gains.report(best_x, sc),
            best_fitness=float(opt.F[0]),
            history=list(problem.history),
            individuals=list(problem.individuals),
            reference_fitness=refs,
            evaluations=problem.evaluations,
            sim_steps_total=problem.sim_steps,
            wall_s=problem.wall_s,
            runner=run.describe(),
            **objective.describe(),  # fitness, robustness
            best_terms=run_terms(sc, best_x, objective),
        )
    except KeyboardInterrupt:
        if ckpt is not None and not resume and not done:  # nothing to resume: leave nothing
            _discard_checkpoint(ckpt, made)
        raise
    finally:
        if own_runner:
            run.close()


__all__ = [
    "CHECKPOINT_NAME",
    "PAPER_GENERATIONS",
    "PAPER_POPULATION",
    "REFERENCE_GAINS",
    "GainProblem",
    "TuningError",
    "TuningInterrupted",
    "TuningResult",
    "read_checkpoint",
    "reference_fitness",
    "reference_points",
    "resolve_objective",
    "resolve_scenario",
    "tune",
]
