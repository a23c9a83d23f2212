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
generator in the algorithm) and checkpointed with dill after every
generation, so an interrupted run resumed from its checkpoint ends with
exactly the result of an uninterrupted one.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import pickle
import sys
import time
import types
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
from multifinger.exceptions import MultifingerError, RunInterrupted, SpecError
from multifinger.io_utils import (
    OutputGroup,
    atomic_path,
    atomic_write_bytes,
    atomic_write_text,
    check_output_dir,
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
CHECKPOINT_FORMAT = "multifinger-tuning-checkpoint/2"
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
    history, counters), so that one dill pickle of the algorithm holds it all.
    The runner is dropped when pickled and re-attached by :func:`tune`.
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

    def plot(self, path: str | Path) -> Path:
        """Convergence plot (best and mean fitness per generation), PNG."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        gen = [h["generation"] for h in self.history]
        fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=110)
        ax.semilogy(gen, [h["best"] for h in self.history], "o-", ms=3, label="best")
        ax.semilogy(gen, [h["mean"] for h in self.history], "s--", ms=3, label="population mean")
        labels: dict[float, list[str]] = {}
        for name, ref in self.reference_fitness.items():
            labels.setdefault(ref["fitness"], []).append(name)
        for k, (value, names) in enumerate(sorted(labels.items())):
            color = f"C{k + 2}"
            ax.axhline(value, lw=0.9, ls=":", color=color)
            ax.annotate(
                f"{' = '.join(names)} gains: {value:.4g}",
                (gen[-1] if gen else 1, value),
                ha="right",
                va="bottom",
                fontsize=8,
                color=color,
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
        ax.legend()
        fig.tight_layout()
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


def _write_atomic(path: Path, blob: bytes) -> None:
    atomic_write_bytes(path, blob, "--checkpoint")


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

    The write (with its fsync, ~2.5 ms) was serial time in which the workers
    wait. One write is in flight at a time: :meth:`put` first waits for the
    previous one (re-raising its error), :meth:`flush` for the last.
    """

    def __init__(self) -> None:
        from concurrent.futures import ThreadPoolExecutor

        self._pool = ThreadPoolExecutor(1, thread_name_prefix="multifinger-checkpoint")
        self._pending: Any = None

    def put(self, path: Path, blob: bytes) -> None:
        """Write ``blob`` to ``path`` atomically, in the background."""
        self.flush()
        self._pending = self._pool.submit(_write_atomic, path, blob)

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


def _named(module: str, qualname: str) -> Any:
    """The object at ``module.qualname`` (how a checkpoint names a decorated function)."""
    import importlib

    target: Any = importlib.import_module(module)
    for part in qualname.split("."):
        target = getattr(target, part)
    return target


def _decorated_name(wrapper: types.FunctionType) -> tuple[str, str] | None:
    """``(module, qualname)`` under which ``wrapper`` (a decorator's closure) is defined, if any.

    A decorated module-level function or method is stored under its
    original function's name: the wrapper is whatever that name resolves to.
    """
    for cell in wrapper.__closure__ or ():
        try:
            inner = cell.cell_contents
        except ValueError:  # an empty cell
            continue
        if not isinstance(inner, types.FunctionType) or "<locals>" in inner.__qualname__:
            continue
        try:
            if _named(inner.__module__, inner.__qualname__) is wrapper:
                return inner.__module__, inner.__qualname__
        except (ImportError, AttributeError):
            continue
    return None


class _CheckpointPickler(pickle.Pickler):
    """The C pickler, which names decorated functions instead of copying them.

    pymoo's algorithms hold local functions (the wrappers of its
    ``default_random_state`` decorator) that the C pickler cannot pickle.
    Each is saved as the name of the module-level function or method it
    decorates (which is the wrapper itself once imported); any other local
    function goes to dill. dill's pure-Python pickler took 25 ms per
    generation for the whole algorithm, and 2.5 ms for those functions
    alone: serial time in which the workers wait. The stream is a plain
    pickle: ``dill.load`` (or ``pickle.load``) reads it.
    """

    def reducer_override(self, obj: Any) -> Any:
        if isinstance(obj, types.FunctionType) and "<locals>" in obj.__qualname__:
            name = _decorated_name(obj)
            if name is not None:
                return _named, name
            import dill

            return dill.loads, (dill.dumps(obj),)
        return NotImplemented


def checkpoint_bytes(obj: Any) -> bytes:
    """``obj`` pickled for a checkpoint (see :class:`_CheckpointPickler`)."""
    buffer = io.BytesIO()
    _CheckpointPickler(buffer, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buffer.getvalue()


def _load_checkpoint(path: Path) -> dict[str, Any]:
    import dill

    try:
        with open(path, "rb") as f:
            state = dill.load(f)
    except FileNotFoundError:
        raise TuningError(
            f"{path}: no checkpoint to resume; run without --resume to start a new tuning"
        ) from None
    except Exception as e:  # a truncated or foreign file
        raise TuningError(f"{path}: not a readable tuning checkpoint ({e})") from None
    if isinstance(state, dict) and str(state.get("format", "")).startswith(
        "multifinger-tuning-checkpoint/"
    ):
        if state["format"] != CHECKPOINT_FORMAT:
            raise TuningError(
                f"{path}: a tuning checkpoint of another multifinger version "
                f"({state['format']}, this one reads {CHECKPOINT_FORMAT}); start a new run "
                "in another --checkpoint folder"
            )
    else:
        raise TuningError(f"{path}: not a multifinger tuning checkpoint")
    state["algorithm"].problem.individuals = pickle.loads(state.pop("individuals"))
    return state


def _check_same(saved: dict[str, Any], wanted: dict[str, Any], path: Path) -> None:
    for key, value in wanted.items():
        old = saved[key]
        if old != value:
            show_old, show_new = _show(old), _show(value)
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
            generation and on KeyboardInterrupt); None: no checkpoint.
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
        if resume:
            assert ckpt is not None
            state = _load_checkpoint(ckpt)
            _check_same(state["config"], config, ckpt)
            algorithm = state["algorithm"]
            done = int(state["done"])
            if generations < done:
                raise SpecError(
                    "generations",
                    generations,
                    f"must be >= {done}: the checkpoint {ckpt} already holds {done} generations",
                )
            problem = algorithm.problem
        else:
            problem = GainProblem(sc, objective, run)
            algorithm = GA(pop_size=population, n_offsprings=population, eliminate_duplicates=True)
            algorithm.setup(
                problem,
                termination=MaximumGenerationTermination(generations),
                seed=seed,
                verbose=False,
            )
            done = 0
        problem.runner = run
        algorithm.termination = MaximumGenerationTermination(generations)
        if done:
            algorithm.termination.update(algorithm)

        def snapshot() -> bytes:
            # The record of every individual grows to thousands of plain dicts;
            # they travel beside the algorithm as one C-pickled blob.
            individuals = problem.individuals
            problem.individuals = []
            try:
                return checkpoint_bytes(
                    {
                        "format": CHECKPOINT_FORMAT,
                        "config": config,
                        "algorithm": algorithm,
                        "done": done,
                        "individuals": pickle.dumps(individuals, protocol=pickle.HIGHEST_PROTOCOL),
                    }
                )
            finally:
                problem.individuals = individuals

        blob = snapshot() if ckpt is not None else b""
        if ckpt is not None and not resume:
            _write_atomic(ckpt, blob)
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
                        blob = snapshot()
                        writer.put(ckpt, blob)
                    rate = (problem.evaluations - evals0) / elapsed if elapsed > 0 else 0.0
                    bar.set_postfix(best=f"{best:.5g}", evals_per_s=f"{rate:.1f}", refresh=False)
                    bar.update(1)
            writer.close()
        except KeyboardInterrupt:
            with contextlib.suppress(Exception):
                writer.close()  # a failed write is replaced by the one below
            if ckpt is not None and blob and (done or resume):
                _write_atomic(ckpt, blob)  # the last completed generation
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
    "reference_fitness",
    "reference_points",
    "resolve_objective",
    "resolve_scenario",
    "tune",
]
