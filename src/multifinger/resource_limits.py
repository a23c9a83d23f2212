"""Upper bounds on what a run may ask for, checked before any work starts.

Each bound keeps a mistyped value (an extra zero or three) from running for
hours or exhausting the memory; the reason for each number is given with it
and in ``docs/simulation.md`` ("Limits"). The memory a simulation's logs
need is estimated from its size (:func:`log_bytes`) and compared with the
memory available now (:func:`available_memory`) before anything is
allocated (:func:`check_log_memory`).
"""

from __future__ import annotations

import logging
import math
import os
from pathlib import Path

from multifinger.exceptions import MemoryLimitError

log = logging.getLogger(__name__)

#: Plant integration steps per control period. 1000 at the 1 kHz control rate is a 1 µs
#: plant step, far below any stiffness this project simulates (the contact checks ask
#: for a few); every substep costs a full dynamics evaluation.
MAX_SUBSTEPS = 1000

#: Random pushes of one scenario. The pushes are summed at every step (a few µs each);
#: 100 already double the cost of a grasp step.
MAX_RANDOM_PUSHES = 100

#: Frames per second of a view. Screens show at most 240; every frame is one
#: message to the browser (live) or one keyframe in the HTML page.
MAX_FPS = 240.0

#: Individuals per generation of the genetic algorithm (the paper's: 30). Each is one
#: simulation per generation, and every individual is kept in ``tuning.json``.
MAX_POPULATION = 10_000

#: Trials of a robustness campaign (``--trials``, or its N^keys grid): each is a
#: simulation, and each is a row of ``campaign.json`` and ``campaign.csv``.
MAX_TRIALS = 1_000_000

#: A campaign of more trials than this is logged as a warning with its number.
WARN_TRIALS = 10_000

#: Share of the available memory a run's logs may take (the rest: the program,
#: the copies made when the result is written).
MEMORY_FRACTION = 0.8

_GB = 1e9


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation now, or None if unknown.

    Linux's ``MemAvailable`` (free memory plus the caches the kernel can drop),
    else the free physical pages (``os.sysconf("SC_AVPHYS_PAGES")``).
    """
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def log_bytes(
    samples: int,
    n_joints: int,
    n_fingers: int,
    *,
    world_width: int = 0,
    runs: int = 1,
) -> int:
    """Bytes (float64) of the logs of a simulation of ``samples`` samples.

    Per sample and run: the state row (q, v and the fingertips' positions,
    velocities and forces: 2 n + 9 N), the commanded and the applied
    torques (2 n), the measured forces (3 N), the references (q, v: 2 n; the
    fingertips': 6 N) and the free object's row twice (the log and the
    unpacked series: 2 ``world_width``).

    Args:
        samples: Samples kept per run.
        n_joints: Joints n of the hand.
        n_fingers: Fingertips N.
        world_width: Floats per sample of the free object's log (0: none).
        runs: Runs logged side by side (a batch).
    """
    per_sample = 6 * n_joints + 18 * n_fingers + 2 * world_width
    return 8 * per_sample * int(samples) * int(runs)


def check_log_memory(
    need: int,
    samples: int,
    steps: int,
    *,
    what: str = "the run",
    advice: str | None = None,
) -> None:
    """Refuse a run whose logs would not fit in memory, before anything is allocated.

    Args:
        need: Bytes the logs need (:func:`log_bytes`).
        samples: Samples that would be kept (for the advice).
        steps: Simulated steps (for the ``log_every`` advice).
        what: What is refused, for the message.
        advice: What to do instead (default: a shorter run, or ``log_every``).

    Raises:
        MemoryLimitError: If ``need`` exceeds :data:`MEMORY_FRACTION` of
            :func:`available_memory`; the message gives both in GB and the
            ``log_every`` that would fit.
    """
    free = available_memory()
    if free is None:
        return
    allowed = MEMORY_FRACTION * free
    if need <= allowed:
        return
    if advice is None:
        every = max(2, math.ceil(need / allowed))
        advice = (
            f"simulate a shorter run, or keep every k-th step (log_every = {every} or more in "
            f"the scenario, --log-every {every} for multifinger simulate)"
        )
    raise MemoryLimitError(
        need,
        int(allowed),
        f"the logs of {what} need {need / _GB:.3g} GB of memory ({samples} samples), more than "
        f"the {allowed / _GB:.3g} GB available ({MEMORY_FRACTION:.0%} of {free / _GB:.3g} GB "
        f"free): {advice}",
    )


__all__ = [
    "MAX_FPS",
    "MAX_POPULATION",
    "MAX_RANDOM_PUSHES",
    "MAX_SUBSTEPS",
    "MAX_TRIALS",
    "MEMORY_FRACTION",
    "WARN_TRIALS",
    "available_memory",
    "check_log_memory",
    "log_bytes",
]
