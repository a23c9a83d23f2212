"""Cost of a robustness campaign per trial, against a single run measured in the same run.

The campaign is ``tripod-hold`` shortened to ``--duration`` (default 2 s),
varying ``contact.friction`` on 0.2:0.9 and ``object.mass`` on 0.02:0.2 (the
docs' campaign). We time, in the same run:

* ``single run``: ``Scenario.run`` + ``Scenario.summary`` of the unvaried
  scenario in this process, best of ``--repeats`` (the floor: a campaign
  cannot cost less per trial on one core);
* ``serial``: :func:`multifinger.robustness.run_campaign` in this process,
  wall time per trial (variant built with nested ``dataclasses.replace``, its
  checks, run, summary, checkpoint-free);
* ``workers``: the same with ``--workers`` processes over ``--trials``
  trials, wall time per trial (pool start-up included) and the projection to
  1 000 trials;
* ``workers, no early stop``: the same trials with every run simulated for
  the whole duration (``prepare(..., early_stop=False)``): the early-stop
  ratio is the campaign's CPU time with the stop over that without (the
  verdicts are the same, tests/test_robustness_campaign.py checks it).

Each is given as wall time and as CPU time (the thread's, ``time.thread_time``;
for a campaign the mean of the trials' ``cpu_s``). Ratios are per-trial
cost / single run (the unvaried scenario, which holds its object). Variants
differ in cost (a dropped object ends its run at the drop, by default;
refused variants cost only their checks), so the campaign ratios are below 1. Machines are shared:
the load average is printed with the results, and only ratios measured in the
same run mean anything. Goals: 1 000 trials in < 300 s on 2 cores (issue 11),
≤ 45 s on 2 workers (issue 17); the verdict line compares both the wall time
at this load and the CPU time per worker (the wall time on idle cores).

``--profile`` runs one trial under cProfile and prints where its time goes.

``--against SRC`` compares two versions of the code fairly on a shared
machine: two serial campaigns of ``--ab-trials`` trials run **at the same
time**, one importing this checkout's package, one the package under
``SRC`` (e.g. an exported older commit's ``src``), so both see the same
load; each prints its runs' CPU time, in all and per outcome.

Run:
    python benchmarks/bench_campaign.py [--trials 100] [--workers 2] [--duration 2]
        [--repeats 3] [--serial-trials 20] [--profile] [--json OUT]
    python benchmarks/bench_campaign.py --against OLD/src [--ab-trials 150]
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import platform
import pstats
import subprocess
import sys
import time
from pathlib import Path

from multifinger.robustness import prepare, run_campaign, run_trial
from multifinger.scenarios import scenario

VARY = ("contact.friction=0.2:0.9", "object.mass=0.02:0.2")
GOAL_S = 45.0  # 1000 trials on 2 workers (issue 17; issue 11's was 300 s)


def single_run(sc, repeats: int) -> tuple[float, float]:
    """Best wall and CPU time [s] of one run + summary, in this process."""
    best_wall = best_cpu = float("inf")
    for _ in range(repeats):
        t, c = time.perf_counter(), time.thread_time()
        sc.summary(sc.run())
        best_cpu = min(best_cpu, time.thread_time() - c)
        best_wall = min(best_wall, time.perf_counter() - t)
    return best_wall, best_cpu


def campaign_cost(campaign, workers: int) -> dict:
    """Wall time per trial and mean CPU time per trial of a whole campaign."""
    t = time.perf_counter()
    result = run_campaign(campaign, workers=workers)
    wall = time.perf_counter() - t
    outcomes: dict[str, int] = {}
    for e in result.entries:
        key = "dropped" if e["status"] == "ok" and e["dropped"] else e["status"]
        outcomes[key] = outcomes.get(key, 0) + 1
    n = len(result.entries)
    return {
        "trials": n,
        "wall_s": wall,
        "wall_per_trial_s": wall / n,
        "cpu_per_trial_s": sum(e["cpu_s"] for e in result.entries) / n,
        "outcomes": outcomes,
    }


def outcome(entry: dict) -> str:
    """held, dropped, or the status of a run that did not finish."""
    if entry["status"] != "ok":
        return entry["status"]
    return "dropped" if entry["dropped"] else "held"


def serial_json(duration: float, trials: int, seed: int) -> None:
    """One serial campaign; print its runs' CPU time as one JSON line (for ``--against``)."""
    sc = scenario("tripod-hold", {"duration": duration})
    sc.summary(sc.run())  # imports and compiled kernels loaded before the clock starts
    t = time.perf_counter()
    result = run_campaign(prepare(sc, trials, VARY, seed=seed), workers=1)
    wall = time.perf_counter() - t
    by: dict[str, list[float]] = {}
    for e in result.entries:
        by.setdefault(outcome(e), []).append(e["cpu_s"])
    print(
        json.dumps(
            {
                "wall_s": wall,
                "cpu_s": sum(sum(v) for v in by.values()),
                "by_outcome": {
                    k: {"runs": len(v), "mean_cpu_s": sum(v) / len(v)} for k, v in by.items()
                },
                "load_average": os.getloadavg()[0],
            }
        )
    )


def against(src: Path, duration: float, trials: int, seed: int) -> None:
    """This checkout's package and the one under ``src``, serial campaigns at the same time."""
    args = [sys.executable, __file__, "--serial-json", "--duration", str(duration)]
    args += ["--ab-trials", str(trials), "--seed", str(seed)]
    here = Path(__file__).resolve().parent.parent / "src"
    procs = {}
    for name, path in (("this checkout", here), (str(src), src.resolve())):
        env = {**os.environ, "PYTHONPATH": str(path)}
        procs[name] = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, text=True)
    out = {
        name: json.loads(p.communicate()[0].strip().splitlines()[-1]) for name, p in procs.items()
    }
    print(
        f"{trials} trials, serial, both at once; load average {os.getloadavg()[0]:.2f} at the end"
    )
    for name, r in out.items():
        parts = ", ".join(
            f"{k} {v['runs']} x {v['mean_cpu_s']:.3f} s" for k, v in sorted(r["by_outcome"].items())
        )
        print(f"  {name}: runs' CPU {r['cpu_s']:.1f} s (wall {r['wall_s']:.0f} s); {parts}")
    (a, ra), (b, rb) = out.items()
    print(f"  CPU ratio {a} / {b}: {ra['cpu_s'] / rb['cpu_s']:.3f}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=100, help="trials of the parallel campaign")
    p.add_argument("--serial-trials", type=int, default=20, help="trials of the serial one")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--duration", type=float, default=2.0, help="simulated time per trial [s]")
    p.add_argument("--repeats", type=int, default=3, help="single-run repeats (best of)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--profile", action="store_true", help="cProfile one trial")
    p.add_argument("--json", type=Path, help="also write the numbers here")
    p.add_argument("--against", type=Path, help="another version's src folder (see above)")
    p.add_argument("--ab-trials", type=int, default=150, help="trials of each --against run")
    p.add_argument("--serial-json", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.serial_json:
        serial_json(args.duration, args.ab_trials, args.seed)
        return
    if args.against is not None:
        against(args.against, args.duration, args.ab_trials, args.seed)
        return

    sc = scenario("tripod-hold", {"duration": args.duration})
    load_before = os.getloadavg()
    base_wall, base_cpu = single_run(sc, args.repeats)
    serial = campaign_cost(prepare(sc, args.serial_trials, VARY, seed=args.seed), 1)
    par_c = prepare(sc, args.trials, VARY, seed=args.seed)
    par = campaign_cost(par_c, args.workers)
    full = campaign_cost(
        prepare(sc, args.trials, VARY, seed=args.seed, early_stop=False), args.workers
    )
    load_after = os.getloadavg()
    print(
        f"tripod-hold, {args.duration:g} s per trial, vary {' '.join(VARY)}; "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load average "
        f"{load_before[0]:.2f} before / {load_after[0]:.2f} after"
    )
    print(f"{'':26s} {'wall/trial':>10s} {'ratio':>6s} {'cpu/trial':>10s} {'ratio':>6s}  outcomes")
    print(f"{'single run (best)':26s} {base_wall:10.3f} {1:6.2f} {base_cpu:10.3f} {1:6.2f}")
    for name, r in (
        (f"serial, {serial['trials']} trials", serial),
        (f"{args.workers} workers, {par['trials']} trials", par),
        ("  the same, no early stop", full),
    ):
        print(
            f"{name:26s} {r['wall_per_trial_s']:10.3f} {r['wall_per_trial_s'] / base_wall:6.2f} "
            f"{r['cpu_per_trial_s']:10.3f} {r['cpu_per_trial_s'] / base_cpu:6.2f}  "
            f"{r['outcomes']}"
        )
    projected = par["wall_per_trial_s"] * 1000
    idle = par["cpu_per_trial_s"] * 1000 / args.workers
    verdict = "meets" if projected <= GOAL_S else "MISSES"
    idle_verdict = "meets" if idle <= GOAL_S else "MISSES"
    print(
        f"1000 trials with {args.workers} workers: {projected:.0f} s at this load "
        f"({verdict} the {GOAL_S:.0f} s goal); {idle:.0f} s of CPU per worker (the wall time "
        f"on {args.workers} otherwise idle cores: {idle_verdict} it); speed-up over serial "
        f"{serial['wall_per_trial_s'] / par['wall_per_trial_s']:.2f}x"
    )
    print(
        f"early stop: {par['cpu_per_trial_s'] / full['cpu_per_trial_s']:.2f}x the CPU time and "
        f"{par['wall_per_trial_s'] / full['wall_per_trial_s']:.2f}x the wall time of the same "
        f"campaign without it"
    )
    if args.profile:
        prof = cProfile.Profile()
        prof.runcall(run_trial, par_c, 0)
        pstats.Stats(prof).sort_stats("cumulative").print_stats(25)
    if args.json:
        numbers = {
            "duration_s": args.duration,
            "single_run_wall_s": base_wall,
            "single_run_cpu_s": base_cpu,
            "serial": serial,
            "parallel": {**par, "workers": args.workers},
            "parallel_no_early_stop": {**full, "workers": args.workers},
            "early_stop_cpu_ratio": par["cpu_per_trial_s"] / full["cpu_per_trial_s"],
            "projected_1000_s_at_this_load": projected,
            "cpu_1000_s_per_worker": idle,
            "load_average": [load_before[0], load_after[0]],
        }
        args.json.write_text(json.dumps(numbers, indent=2) + "\n")


if __name__ == "__main__":
    main()
