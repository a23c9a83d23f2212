"""A robustness campaign: many variants of one grasp scenario, each run and scored.

:func:`prepare` resolves what to vary against the scenario (dotted paths,
aliases, numeric fields, the ``--compare`` settings, the scenario's own
``seed`` fields) and fails before anything runs; :func:`run_trial` builds and
runs one variant; :func:`run_campaign` runs all of them on a runner (this
process, a process pool, a Dask cluster), checkpointing after every chunk.

A *case* is one trial under one ``--compare`` setting; case ``c`` is trial
``c // S`` under setting ``c % S`` (S settings, 1 without ``--compare``), so
the same trial (same values, same seeds) runs under every setting.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import json
import logging
import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from multifinger.control.grasp_controller import counting_failures_only
from multifinger.exceptions import (
    CampaignError,
    DamagedFileError,
    FieldPathError,
    MultifingerError,
    NotBatchableError,
    OutputPathError,
    SimulationDivergedError,
    SpecError,
)
from multifinger.io_utils import atomic_write_text, check_output_dir, locks_keyword
from multifinger.model.reuse import reusing_models
from multifinger.resource_limits import MAX_TRIALS, WARN_TRIALS
from multifinger.robustness.paths import (
    coerce,
    get_path,
    numeric_field,
    resolve_key,
    seed_paths,
    set_path,
)
from multifinger.robustness.sampling import (
    Comparison,
    Variation,
    n_trials,
    settings_product,
    trial_seeds,
    trial_values,
)
from multifinger.scenarios import Scenario
from multifinger.simulation.lockstep import prepare_run, run_prepared

log = logging.getLogger(__name__)

#: File name of the checkpoint inside the ``--checkpoint`` folder.
CHECKPOINT_NAME = "campaign-checkpoint.json"
CHECKPOINT_FORMAT = "multifinger-campaign-checkpoint/1"

#: The per-trial metrics, in CSV column order.
METRICS = (
    "dropped",
    "max_position_error_mm",
    "max_slip_mm",
    "min_friction_margin",
    "allocation_failures",
)


@dataclass(frozen=True)
class Campaign:
    """A resolved campaign: the base scenario and what every trial changes.

    Build it with :func:`prepare`, which checks every key against the scenario.

    Attributes:
        scenario: The base scenario (duration already applied).
        trials: ``--trials``: trials, or points per key with ``grid``.
        variations: Varied fields (canonical dotted paths).
        grid: A full grid instead of uniform draws.
        seed: Campaign seed.
        compare: The comparisons; every trial runs under each combination of
            their values (none: once).
        seeds: Paths of the scenario's own ``seed`` fields, set per trial.
        early_stop: End each run once its object is dropped
            (``Scenario.run(stop_on_drop=True)``): the ``dropped`` verdict is
            that of the full run, the metrics cover the samples up to the stop.
        lockstep: Run a chunk's batchable cases together
            (:func:`run_lockstep_cases`; the same entries but the timings);
            False: one after the other. Not part of :meth:`config` (the
            results do not depend on it).
    """

    scenario: Scenario
    trials: int
    variations: tuple[Variation, ...] = ()
    grid: bool = False
    seed: int = 0
    compare: tuple[Comparison, ...] = ()
    seeds: tuple[str, ...] = ()
    early_stop: bool = True
    lockstep: bool = True

    @property
    def n_trials(self) -> int:
        """Number of trials (before ``--compare`` multiplies them)."""
        return n_trials(self.trials, self.variations, self.grid)

    @property
    def compare_keys(self) -> tuple[str, ...]:
        """The compared fields, in ``--compare`` order."""
        return tuple(c.key for c in self.compare)

    @functools.cached_property
    def _combos(self) -> list[Any]:
        """:func:`settings_product` of the comparisons (computed once)."""
        return settings_product(self.compare)

    @functools.cached_property
    def settings(self) -> tuple[Any, ...]:
        """Each setting as ``campaign.json`` records it (``entry["setting"]``).

        ``(None,)`` without ``--compare``; with one, the labels of its values
        (the values themselves for numbers and text); with several, one dict
        ``{key: label}`` per combination (the first key slowest).
        """
        if not self.compare:
            return (None,)
        combos = self._combos
        if len(self.compare) == 1:
            return tuple(combo[0][1] for combo in combos)
        return tuple(
            {c.key: lab for c, (_, lab) in zip(self.compare, combo, strict=True)}
            for combo in combos
        )

    @property
    def n_cases(self) -> int:
        """Trials times settings."""
        return self.n_trials * len(self.settings)

    def case(self, c: int) -> tuple[int, Any]:
        """``(trial, setting)`` of case ``c``."""
        trial, j = divmod(c, len(self.settings))
        return trial, self.settings[j]

    def params(self, trial: int) -> dict[str, float | int]:
        """The varied values of a trial."""
        return trial_values(trial, self.variations, self.trials, self.seed, self.grid)

    def trial_seeds(self, trial: int) -> dict[str, int]:
        """The seeds a trial gives the scenario's own random parts."""
        return trial_seeds(trial, self.seeds, self.seed)

    def variant(self, trial: int, setting: Any = None) -> Scenario:
        """The scenario of one case (its dataclasses' checks run; may raise SpecError).

        Args:
            trial: Trial index.
            setting: One of :attr:`settings` (as :meth:`case` returns it).
        """
        sc = self.scenario
        if self.compare:
            # by repr, as Comparison tells its labels apart (1 == True, yet they differ)
            wanted = repr(setting)
            j = next((j for j, s in enumerate(self.settings) if repr(s) == wanted), None)
            if j is None:
                raise SpecError("setting", setting, f"must be one of {list(self.settings)}")
            combo = self._combos[j]
            for c, (value, _) in zip(self.compare, combo, strict=True):
                sc = set_path(sc, c.key, value)
        for path, value in self.trial_seeds(trial).items():
            if _has_section(sc, path):  # a compared setting may lack the section
                sc = set_path(sc, path, value)
        for path, value in self.params(trial).items():
            sc = set_path(sc, path, value)
        return sc

    @property
    def label(self) -> str:
        """What the progress bar calls the campaign (the scenario's name)."""
        return self.scenario.name

    def run_case(self, case: int) -> dict[str, Any]:
        """Run one case: :func:`run_trial`."""
        return run_trial(self, case)

    def run_cases(self, cases: Sequence[int]) -> list[dict[str, Any]]:
        """Several cases: in lockstep (:func:`run_lockstep_cases`) unless ``lockstep`` is off."""
        if not self.lockstep or len(cases) < 2:
            return [self.run_case(c) for c in cases]
        return run_lockstep_cases(self, cases)

    def check_entry(self, c: int, entry: dict[str, Any]) -> str | None:
        """Why a checkpointed entry of case ``c`` is damaged, or None (it may be reused)."""
        trial, setting = self.case(c)
        wanted = {"case": c, "trial": trial, "params": self.params(trial)}
        wanted["seeds"] = self.trial_seeds(trial)
        if self.compare:
            wanted["setting"] = setting
        reason = check_entry_fields(c, entry, wanted, _ENTRY_TYPES)
        if reason:
            return reason
        if entry["status"] not in ("ok", "error", "diverged"):
            return f"entry {c}: status = {entry['status']!r} is not ok, error or diverged"
        if entry["status"] == "ok" and entry["dropped"] is None:
            return f"entry {c}: a finished run without its dropped verdict"
        return None

    def config(self) -> dict[str, Any]:
        """What identifies the campaign's results (for checkpoints and campaign.json)."""
        return {
            "scenario": self.scenario.name,
            "scenario_sha256": hashlib.sha256(repr(self.scenario).encode()).hexdigest(),
            "duration_s": self.scenario.duration,
            "trials": self.trials,
            "grid": self.grid,
            "seed": self.seed,
            "vary": [
                {"key": v.key, "low": v.low, "high": v.high, "integer": v.integer}
                for v in self.variations
            ],
            "compare": [_compare_config(c) for c in self.compare] or None,
            "seeded_fields": list(self.seeds),
            "early_stop": self.early_stop,
        }


def prepare(
    scenario: Scenario,
    trials: int,
    vary: Sequence[Variation | str] = (),
    *,
    grid: bool = False,
    seed: int = 0,
    compare: Comparison | str | Sequence[Comparison | str] | None = None,
    reseed: bool = True,
    early_stop: bool = True,
) -> Campaign:
    """Check a campaign against its scenario before anything runs.

    Args:
        scenario: The base scenario; it must have an ``[object]`` to hold.
        trials: Trials (uniform draws), or points per key with ``grid``; >= 1.
        vary: Variations, or their ``KEY=LOW:HIGH`` text; keys may be aliases
            (:func:`~multifinger.robustness.paths.resolve_key`).
        grid: A full grid of ``trials`` points per key.
        seed: Campaign seed, >= 0.
        compare: The settings every trial runs under (or ``KEY=A,B`` text),
            or several: every trial then runs under each combination. A
            top-level section takes TOML inline tables as values
            (``impedance={kf1 = 0, kf2 = 0, kp = 0, kv = 0},{...}``), built and
            checked as in a scenario file; ``none`` removes an optional one.
        reseed: Give each trial its own seed for the scenario's ``seed``
            fields (``noise.seed`` ...) not varied or compared explicitly.
        early_stop: End each run once its object is dropped (default); False
            runs every trial for the whole duration.

    Raises:
        SpecError: Naming the option and the key for an unknown key, a
            non-numeric varied field, a bad range, a repeated key or a
            compare value the scenario refuses.
    """
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise SpecError("--trials", trials, "must be an integer >= 1")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SpecError("--seed", seed, "must be an integer >= 0")
    if not isinstance(early_stop, bool):
        raise SpecError("early_stop", early_stop, "must be True or False")
    if scenario.object is None:
        raise SpecError(
            "SCENARIO",
            scenario.name,
            "has no [object]: a robustness campaign scores how often a grasp holds its object",
        )
    if scenario.grasp is None:  # no drop verdict without a grasp (object.dropped is None)
        raise SpecError(
            "SCENARIO",
            scenario.name,
            "has no [grasp]: a robustness campaign scores how often a grasp holds its object",
        )
    variations: list[Variation] = []
    for item in vary:
        var = Variation.parse(item) if isinstance(item, str) else item
        key = _resolved(scenario, var.key, "--vary")
        try:
            kind = numeric_field(scenario, key)
        except FieldPathError as e:
            raise FieldPathError(f"--vary {key}", e.reason) from None
        variations.append(dataclasses.replace(var, key=key, integer=kind is int))
    keys = [v.key for v in variations]
    repeated = sorted({k for k in keys if keys.count(k) > 1})
    if repeated:
        raise SpecError("--vary", repeated[0], "is given twice")
    if compare is None:
        items: list[Comparison | str] = []
    elif isinstance(compare, (str, Comparison)):
        items = [compare]
    else:
        items = list(compare)
    comparisons = [_comparison(scenario, item) for item in items]
    for c in comparisons:
        if c.key in keys:
            raise SpecError("--compare", c.key, "is also varied with --vary: pick one")
    compared = [c.key for c in comparisons]
    twice = sorted({k for k in compared if compared.count(k) > 1})
    if twice:
        raise SpecError("--compare", twice[0], "is given twice")
    seeds: tuple[str, ...] = ()
    if reseed:
        fixed = set(keys) | set(compared)
        found = seed_paths(scenario)
        for c in comparisons:  # a compared section may bring seed fields of its own
            for value in c.values:
                found += seed_paths(set_path(scenario, c.key, value))
        seeds = tuple(p for p in dict.fromkeys(found) if p not in fixed)
    total = n_trials(trials, variations, grid)
    settings = math.prod(len(c.values) for c in comparisons)
    runs = total * settings
    how = [f"{trials}^{len(variations)} grid points" if grid and variations else "trials"]
    if settings > 1:
        how.append(f"x {settings} compared settings")
    if runs > MAX_TRIALS:
        raise SpecError(
            "--trials",
            trials,
            f"gives {runs} runs ({' '.join(how)}), more than {MAX_TRIALS} (each is a "
            "simulation and a row of campaign.json): use fewer trials, keys or settings",
        )
    if runs > WARN_TRIALS:
        log.warning("%s: the campaign runs %d simulations (%s)", scenario.name, runs, " ".join(how))
    return Campaign(
        scenario, trials, tuple(variations), grid, seed, tuple(comparisons), seeds, early_stop
    )


def _comparison(scenario: Scenario, item: Comparison | str) -> Comparison:
    """One ``--compare`` resolved against the scenario, every value tried once."""
    if isinstance(item, str):
        raw_key, texts = Comparison.split(item)
        key = _resolved(scenario, raw_key, "--compare")
        values = tuple(_compare_value(scenario, key, t) for t in texts)
        labels = tuple(
            " ".join(t.split()) if t.lstrip().startswith("{") else value
            for t, value in zip(texts, values, strict=True)
        )
        comparison = Comparison(key, values, labels)
    else:
        key = _resolved(scenario, item.key, "--compare")
        comparison = Comparison(key, item.values, item.labels)
    for value in comparison.values:  # refused settings fail now, not in every trial
        try:
            set_path(scenario, key, value)
        except FieldPathError:
            raise
        except SpecError as e:
            raise SpecError(f"--compare {e.field}", e.value, e.valid) from None
    return comparison


def _compare_value(scenario: Scenario, key: str, text: str) -> Any:
    """A ``--compare`` value: a section from an inline table, else by the field's type."""
    if not text.lstrip().startswith("{"):
        return coerce(scenario, key, text)
    if "." in key or "[" in key:
        raise SpecError(
            f"--compare {key}",
            text,
            "an inline table sets a whole top-level section (impedance, sensors, mismatch, ...)",
        )
    from multifinger.scenarios.toml_io import section_from_toml

    try:
        return section_from_toml(key, text)
    except SpecError as e:
        raise SpecError(f"--compare {e.field}", e.value, e.valid) from None


def _compare_config(c: Comparison) -> dict[str, Any]:
    out: dict[str, Any] = {"key": c.key, "values": list(c.labels)}  # set by Comparison
    if list(c.values) != out["values"]:  # labels stand for other values: identify those too
        out["values_sha256"] = hashlib.sha256(repr(c.values).encode()).hexdigest()
    return out


def _has_section(sc: Scenario, path: str) -> bool:
    """Whether every section on the way to ``path`` is set in ``sc``."""
    try:
        get_path(sc, path)
    except FieldPathError:
        return False
    return True


def _resolved(scenario: Scenario, key: str, option: str) -> str:
    try:
        return resolve_key(scenario, key)
    except FieldPathError as e:
        raise FieldPathError(f"{option} {key}", e.reason, e.valid_fields) from None


def _number(x: Any) -> float | None:
    return None if x is None else float(x)


@contextlib.contextmanager
def _quiet_library_warnings() -> Iterator[None]:
    """Within the block, multifinger's WARNINGs (allocation failures ...) are not shown.

    A campaign counts them per case (``allocation_failures``); a thousand
    warnings on stderr would bury the progress bar. With ``-v`` (INFO
    enabled) they are shown as usual.
    """
    logger = logging.getLogger("multifinger")
    if logger.isEnabledFor(logging.INFO):
        yield
        return
    old = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(old)


def run_trial(campaign: Campaign, case: int) -> dict[str, Any]:
    """Build and run one case; its entry of ``campaign.json``.

    A variant its own checks refuse is recorded with ``status = "error"`` and
    the one-line message; a run that diverges with ``status = "diverged"``.
    """
    with _quiet_library_warnings():
        return _run_trial(campaign, case)


def _entry_of(campaign: Campaign, case: int) -> dict[str, Any]:
    """A case's entry before it runs: what identifies it, the fields at their defaults."""
    trial, setting = campaign.case(case)
    entry: dict[str, Any] = {"case": case, "trial": trial}
    if campaign.compare:
        entry["setting"] = setting
    entry["params"] = campaign.params(trial)
    entry["seeds"] = campaign.trial_seeds(trial)
    entry.update(status="ok", success=False, error=None, diverged=False)
    entry.update(dict.fromkeys(METRICS))
    entry.update(stopped_early=None, simulated_s=None)
    return entry


def _fill(entry: dict[str, Any], simulate: Callable[[], tuple[Scenario, Any]]) -> None:
    """The entry's outcome: ``simulate()`` gives the variant and its result (or raises)."""
    try:
        sc, result = simulate()
        summary = sc.summary(result)
    except SimulationDivergedError as e:
        entry.update(status="diverged", diverged=True, error=" ".join(str(e).split()))
    except MultifingerError as e:
        entry.update(status="error", error=" ".join(str(e).split()))
    except (ValueError, ArithmeticError) as e:  # numpy's LinAlgError is a ValueError
        log.info("case %d: %s", entry["case"], e, exc_info=True)
        entry.update(status="error", error=f"{type(e).__name__}: {' '.join(str(e).split())}")
    else:
        o, contacts = summary["object"], summary["contacts"]
        entry.update(
            dropped=bool(o["dropped"]),
            max_position_error_mm=float(o["max_position_error_mm"]),
            max_slip_mm=float(contacts["max_slip_mm"]),
            min_friction_margin=_number(contacts["min_friction_margin"]),
            allocation_failures=int(summary.get("allocation", {}).get("failures", 0)),
        )
        entry["success"] = not entry["dropped"]
        stopped = summary.get("stopped_early")
        entry["stopped_early"] = None if stopped is None else stopped["reason"]
        entry["simulated_s"] = float(result.t[-1])


def _run_trial(campaign: Campaign, case: int) -> dict[str, Any]:
    trial, setting = campaign.case(case)
    entry = _entry_of(campaign, case)
    start, cpu = time.perf_counter(), time.thread_time()

    def simulate() -> tuple[Scenario, Any]:
        sc = campaign.variant(trial, setting)
        return sc, sc.run(stop_on_drop=campaign.early_stop)

    _fill(entry, simulate)
    # Timings (the only fields that depend on where and how the case ran):
    # the wall time and the CPU time of the thread that ran it (which a shared,
    # oversubscribed machine inflates less).
    entry["wall_s"] = time.perf_counter() - start
    entry["cpu_s"] = time.thread_time() - cpu
    return entry


def _raise(error: BaseException) -> Any:
    raise error


def _pair(sc: Scenario, result: Any) -> tuple[Scenario, Any]:
    return sc, result


def run_lockstep_cases(campaign: Campaign, cases: Sequence[int]) -> list[dict[str, Any]]:
    """Run cases as one lockstep batch (:mod:`multifinger.simulation.lockstep`) where it can.

    Each case's variant is built and its run prepared as ``Scenario.run``
    does; the prepared runs step together; each entry is then filled from its
    run's result exactly as :func:`run_trial` fills it (the same verdicts,
    metrics, counts, stops and simulated times: the runs are the same bit
    for bit). A case the batch refuses
    (:class:`~multifinger.exceptions.NotBatchableError`: noise, sensor
    faults, contact phases, another plant ...) runs alone after the batch,
    by :func:`run_trial`. Timings: each entry's own building and summary plus
    an equal share of the batch's.
    """
    with _quiet_library_warnings():
        return _run_lockstep_cases(campaign, cases)


def _run_lockstep_cases(campaign: Campaign, cases: Sequence[int]) -> list[dict[str, Any]]:
    entries: dict[int, dict[str, Any]] = {}
    prepared: list[tuple[int, Scenario, Any, float, float]] = []
    alone: list[int] = []
    for c in cases:
        trial, setting = campaign.case(c)
        entry = _entry_of(campaign, c)
        start, cpu = time.perf_counter(), time.thread_time()
        try:
            sc = campaign.variant(trial, setting)
            run = prepare_run(sc, campaign.early_stop, len(prepared))
        except NotBatchableError as e:
            log.info("case %d runs alone: %s", c, e)
            alone.append(c)
            continue
        except Exception as e:  # the run's own error: its entry, as run_trial records it
            _fill(entry, functools.partial(_raise, e))
            entry["wall_s"] = time.perf_counter() - start
            entry["cpu_s"] = time.thread_time() - cpu
            entries[c] = entry
            continue
        entries[c] = entry
        prepared.append((c, sc, run, time.perf_counter() - start, time.thread_time() - cpu))
    if prepared:
        start, cpu = time.perf_counter(), time.thread_time()
        try:
            results = run_prepared([run for _, _, run, _, _ in prepared])
        except NotBatchableError as e:
            log.info("cases %s run alone: %s", [c for c, *_ in prepared], e)
            alone.extend(c for c, *_ in prepared)
            prepared = []
            results = []
        wall_share = (time.perf_counter() - start) / max(1, len(prepared))
        cpu_share = (time.thread_time() - cpu) / max(1, len(prepared))
        for (c, sc, _, wall, used), got in zip(prepared, results, strict=True):
            entry = entries[c]
            start, cpu = time.perf_counter(), time.thread_time()
            if isinstance(got, BaseException):
                _fill(entry, functools.partial(_raise, got))
            else:
                _fill(entry, functools.partial(_pair, sc, got))
            entry["wall_s"] = wall + wall_share + time.perf_counter() - start
            entry["cpu_s"] = used + cpu_share + time.thread_time() - cpu
    for c in alone:
        entries[c] = _run_trial(campaign, c)
    return [entries[c] for c in cases]


def run_chunk(campaign: Any, cases: Sequence[int]) -> list[dict[str, Any]]:
    """Run several cases (one task of a runner): ``campaign.run_cases``, else ``run_case`` of each.

    A :class:`Campaign` runs the chunk's batchable cases as one lockstep
    batch (:func:`run_lockstep_cases`: the same entries but the timings),
    each run with a hand of its own (one per place in the batch, built once
    per chunk). Cases run one after the other share their hand models
    (:func:`~multifinger.model.reuse.reusing_models`: each hand built once
    per chunk, not once per case; the same numbers), and allocation failures
    are counted, not diagnosed
    (:func:`~multifinger.control.grasp_controller.counting_failures_only`:
    an entry records only ``allocation_failures``; the same runs).
    """
    with reusing_models(), counting_failures_only():
        run_cases = getattr(campaign, "run_cases", None)
        if run_cases is not None:
            return run_cases(cases)  # type: ignore[no-any-return]
        return [campaign.run_case(c) for c in cases]


# --------------------------------------------------------------------------- checkpoints


def _read_checkpoint(path: Path, campaign: Any) -> dict[int, dict[str, Any]]:
    try:
        state = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CampaignError(
            f"{path}: no checkpoint to resume; run without --resume to start the campaign"
        ) from None
    except (OSError, ValueError) as e:
        raise CampaignError(f"{path}: not a readable campaign checkpoint ({e})") from None
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise CampaignError(f"{path}: not a multifinger campaign checkpoint")
    saved, wanted = state.get("config"), _jsonable(campaign.config())
    if saved != wanted:
        differ = [k for k in wanted if saved.get(k) != wanted[k]] if isinstance(saved, dict) else []
        what = ", ".join(differ) or "its settings"
        raise CampaignError(
            f"{path} was written for another campaign (different {what}); resume with the same "
            "scenario and options, or use another --checkpoint folder"
        )
    return _checked_entries(path, campaign, state.get("entries"))


#: Type of each field of a checkpointed entry (besides ``case``, ``trial``,
#: ``setting``, ``params``, ``seeds``, which must equal what the campaign gives).
_ENTRY_TYPES: dict[str, tuple[type, ...]] = {
    "status": (str,),
    "success": (bool,),
    "error": (str, type(None)),
    "diverged": (bool,),
    "dropped": (bool, type(None)),
    "max_position_error_mm": (int, float, type(None)),
    "max_slip_mm": (int, float, type(None)),
    "min_friction_margin": (int, float, type(None)),
    "allocation_failures": (int, type(None)),
    "stopped_early": (str, type(None)),
    "simulated_s": (int, float, type(None)),
    "wall_s": (int, float),
    "cpu_s": (int, float),
}


def _checked_entries(path: Path, campaign: Any, entries: Any) -> dict[int, dict[str, Any]]:
    """The checkpoint's entries by case, each checked by ``campaign.check_entry``.

    Raises:
        DamagedFileError: For entries that are not a table, a case out of
            range, or an entry its campaign refuses (the wrong trial, setting,
            values or seeds, a missing field or one of the wrong type).
    """

    def damaged(reason: str) -> DamagedFileError:
        return DamagedFileError(
            "checkpoint", str(path), f"{reason}; start again in another --checkpoint folder"
        )

    if not isinstance(entries, dict):
        raise damaged("entries is not a table of case -> entry")
    out: dict[int, dict[str, Any]] = {}
    for key, entry in entries.items():
        if not (isinstance(key, str) and key.isdigit() and int(key) < campaign.n_cases):
            raise damaged(f"entry {key!r} is not a case of 0..{campaign.n_cases - 1}")
        c = int(key)
        if not isinstance(entry, dict) or not entry:
            raise damaged(f"entry {c} is {entry!r}, not a run's record")
        reason = campaign.check_entry(c, entry)
        if reason:
            raise damaged(reason)
        out[c] = entry
    return out


def check_entry_fields(
    c: int, entry: dict[str, Any], wanted: dict[str, Any], types: dict[str, tuple[type, ...]]
) -> str | None:
    """Why checkpointed ``entry`` of case ``c`` is damaged, or None.

    Args:
        c: The case.
        entry: Its record, as read.
        wanted: Fields whose values must equal these (as JSON gives them back).
        types: Fields that must be present, with their allowed types (a bool
            only where ``bool`` is listed).
    """
    for name, value in _jsonable(wanted).items():
        if name not in entry:
            return f"entry {c} has no {name}"
        if entry[name] != value or type(entry[name]) is not type(value):
            return f"entry {c}: {name} = {entry[name]!r}, the campaign has {value!r}"
    for name, kinds in types.items():
        if name not in entry:
            return f"entry {c} has no {name}"
        value = entry[name]
        if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
            return f"entry {c}: {name} = {value!r} is of the wrong type"
    return None


def _write_checkpoint(path: Path, campaign: Any, done: dict[int, dict[str, Any]]) -> None:
    state = {
        "format": CHECKPOINT_FORMAT,
        "config": campaign.config(),
        "entries": {str(c): done[c] for c in sorted(done)},
    }
    atomic_write_text(path, json.dumps(state) + "\n", "--checkpoint")


def _jsonable(x: Any) -> Any:
    return json.loads(json.dumps(x))


# --------------------------------------------------------------------------- running


def default_chunk(n_cases: int, workers: int) -> int:
    """Cases per task: about 8 tasks per worker, at most 20 cases each."""
    return max(1, min(20, math.ceil(n_cases / (8 * max(1, workers)))))


@dataclass
class CampaignResult:
    """The entries of every case, in case order, and how they were computed.

    Attributes:
        campaign: What was run.
        entries: One dict per case (see :func:`run_trial`).
        wall_s: Wall time of this call (not of earlier resumed parts) [s].
        runner: The runner's description.
        resumed: Cases taken from the checkpoint.
    """

    campaign: Campaign
    entries: list[dict[str, Any]]
    wall_s: float
    runner: dict[str, Any] = field(default_factory=dict)
    resumed: int = 0


@locks_keyword("checkpoint", "--checkpoint")
def run_campaign(
    campaign: Any,
    *,
    workers: int = 1,
    scheduler: Any = None,
    runner: Any = None,
    chunk_size: int | None = None,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    progress: bool = False,
    on_chunk: Callable[[int, int], None] | None = None,
) -> CampaignResult:
    """Run every case of ``campaign``.

    Args:
        campaign: From :func:`prepare`, or any campaign with the same
            protocol: ``n_cases``, ``config()``, ``label``, ``run_case(c)``
            (a JSON-able dict with ``case`` and ``success``) and
            ``check_entry(c, entry)`` (e.g. :class:`multifinger.rrc.RRCCampaign`).
        workers: Local worker processes (1: this process); with a scheduler,
            ignored.
        scheduler: A Dask scheduler address (``tcp://host:8786``) or client.
        runner: A :class:`~multifinger.tuning.runners.Runner` to use instead
            (not closed here).
        chunk_size: Cases per task (default :func:`default_chunk`). The
            results do not depend on it.
        checkpoint: Folder for ``campaign-checkpoint.json``, rewritten
            (atomically) after every completed chunk; None: no checkpoint.
            The folder is locked while the call runs (``docs/files.md``).
        resume: Continue the checkpoint in ``checkpoint``: only the cases it
            lacks run.
        progress: A tqdm bar on stderr.
        on_chunk: Called as ``on_chunk(done, total)`` after each chunk is
            recorded (and checkpointed).

    Raises:
        CampaignError: A missing (with ``resume``), unreadable or foreign
            checkpoint, or a checkpoint already there without ``resume``.
        KeyboardInterrupt: Re-raised after the completed chunks are checkpointed.
    """
    from tqdm import tqdm

    from multifinger.tuning.runners import make_runner

    start = time.perf_counter()
    path: Path | None = None
    done: dict[int, dict[str, Any]] = {}
    if checkpoint is not None:
        folder = check_output_dir(checkpoint, "--checkpoint")
        path = folder / CHECKPOINT_NAME
        if resume:
            done = _read_checkpoint(path, campaign)
            log.info("resuming %s: %d of %d cases done", path, len(done), campaign.n_cases)
        elif path.exists():
            raise CampaignError(
                f"--checkpoint {folder} already holds a checkpoint ({CHECKPOINT_NAME}): pass "
                "--resume to continue it, or use another folder"
            )
    elif resume:
        raise CampaignError("--resume needs --checkpoint DIR (the folder of the checkpoint)")
    resumed = len(done)
    todo = [c for c in range(campaign.n_cases) if c not in done]
    own = runner is None
    if own:
        runner = make_runner(workers, scheduler)
    size = chunk_size or default_chunk(len(todo), workers)
    chunks = [todo[i : i + size] for i in range(0, len(todo), size)]
    made: list[Path] = []  # folders made for a new checkpoint
    if path is not None and not path.exists():  # the folder is claimed now
        folder_up = path.parent
        while not folder_up.exists() and folder_up != folder_up.parent:
            made.insert(0, folder_up)
            folder_up = folder_up.parent
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise OutputPathError("--checkpoint", str(path.parent), str(e.strerror or e)) from None
        _write_checkpoint(path, campaign, done)
    bar = tqdm(
        total=campaign.n_cases,
        initial=resumed,
        desc=campaign.label,
        unit="run",
        disable=not progress,
        dynamic_ncols=True,
    )
    try:
        for entries in runner.map_unordered(run_chunk, [(campaign, c) for c in chunks]):
            for e in entries:
                done[e["case"]] = e
            if path is not None:
                _write_checkpoint(path, campaign, done)
            bar.update(len(entries))
            failures = sum(1 for e in done.values() if not e["success"])
            bar.set_postfix(failed=failures, refresh=False)
            if on_chunk is not None:
                on_chunk(len(done), campaign.n_cases)
    except KeyboardInterrupt:
        if path is not None and not resume and not done:  # nothing to resume: leave nothing
            with contextlib.suppress(OSError):
                path.unlink()
            for d in reversed(made):
                with contextlib.suppress(OSError):
                    d.rmdir()
        raise
    finally:
        bar.close()
        if own:
            runner.close()
    entries = [_jsonable(done[c]) for c in range(campaign.n_cases)]
    return CampaignResult(
        campaign, entries, time.perf_counter() - start, runner.describe(), resumed
    )


__all__ = [
    "CHECKPOINT_NAME",
    "METRICS",
    "Campaign",
    "CampaignResult",
    "check_entry_fields",
    "default_chunk",
    "prepare",
    "run_campaign",
    "run_chunk",
    "run_lockstep_cases",
    "run_trial",
]
