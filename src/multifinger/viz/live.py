"""Live views: Meshcat's server on localhost, and a simulation streamed to it as it runs.

:func:`stream_scenario` starts Meshcat's server (``meshcat.Visualizer()``
launches it as a subprocess listening on 127.0.0.1 only: ZeroMQ from port
6000, the page from port 7000), draws the hand and the object, then runs the
scenario in short chunks (:class:`ChunkedRun`, 0.1 s of simulated time each)
and sends a frame every ``speed / fps`` simulated seconds, paced so that the
browser sees the motion at real time times ``speed``. Everything is bounded:
``max_seconds`` caps the streaming wall time, ``wait_for_browser`` and
``hold`` are timeouts, and the server is shut down at the end.

The chunks are consecutive :meth:`~multifinger.simulation.Simulator.record`
calls on one simulator, so they join into exactly what :meth:`Scenario.run`
computes. Scenarios with force noise "measured" from a noiseless run (Test 3)
are simulated whole first (the noise power needs the whole clean run), then
streamed at the same pace.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import threading
import time
import webbrowser
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from multifinger.scenarios import Scenario, scenario
from multifinger.simulation import SimulationResult
from multifinger.simulation.object_series import ObjectSeries
from multifinger.simulation.result import ARRAY_FIELDS
from multifinger.viz.object_view import FrictionCones, ObjectFrame
from multifinger.viz.viewer import ForceScale, HandViewer, ViewerError

log = logging.getLogger(__name__)

#: Simulated time per chunk of a live run [s].
DEFAULT_CHUNK = 0.1


@dataclass
class StreamStats:
    """What a live stream did.

    Attributes:
        url: The page that showed it.
        frames: Frames sent.
        sim_time: Simulated time shown [s].
        wall_time: Wall time of the streaming [s].
        completed: Whether the whole run was shown (False if ``max_seconds`` cut it).
        result: The run (the part simulated so far when cut).
    """

    url: str | None
    frames: int
    sim_time: float
    wall_time: float
    completed: bool
    result: SimulationResult | None = None


# ---------------------------------------------------------------------- chunked run
class ChunkedRun:
    """A scenario simulated in chunks, so that it can be shown while it runs.

    Iterating yields the pieces (absolute times; each piece after the first
    starts one sample after the previous one ended); :meth:`result` joins what
    has been simulated into one :class:`SimulationResult`.

    Args:
        sc: The scenario (without noise; see the module docstring).
        chunk: Simulated time per chunk [s].
        duration: Override of the scenario's duration [s].
    """

    def __init__(self, sc: Scenario, chunk: float = DEFAULT_CHUNK, duration: float | None = None):
        self.scenario = sc
        self.plant = sc.plant()
        self.simulator, self.q0 = sc.build(self.plant)
        self.duration = float(sc.duration if duration is None else duration)
        self.chunk_steps = max(1, round(chunk / self.simulator.dt))
        self.pieces: list[SimulationResult] = []

    def __iter__(self) -> Iterator[SimulationResult]:
        sim = self.simulator
        total = round(self.duration / sim.dt) + 1  # samples, as Simulator.run
        sim.reset(self.q0)
        k = 0
        while k < total:
            piece = sim.record(min(self.chunk_steps, total - k))
            piece.metadata = {}
            self.pieces.append(piece)
            yield piece
            k += len(piece.t)

    def result(self) -> SimulationResult:
        """The run so far, with :meth:`Scenario.run`'s metadata."""
        if not self.pieces:
            raise ViewerError("nothing has been simulated yet")
        arrays = {
            name: np.concatenate([getattr(p, name) for p in self.pieces]) for name in ARRAY_FIELDS
        }
        sc, sim = self.scenario, self.simulator
        meta = {
            "dt": sim.dt,
            "substeps": sim.substeps,
            "duration": float(arrays["t"][-1]),
            "scenario": sc.name,
            "hand": sc.hand,
            **sim.controller.describe(),  # as Scenario.run: gains, impedance, allocator
            "streamed": True,
        }
        objects = None
        if sc.object is not None:
            meta["object"] = sc.object.description()
            objects = ObjectSeries.concatenate([p.objects for p in self.pieces if p.objects])
        first = self.pieces[0]
        return SimulationResult(
            **arrays,
            joint_names=first.joint_names,
            tip_frames=first.tip_frames,
            metadata=meta,
            objects=objects,
        )


# ---------------------------------------------------------------------- the server
class _ServerWatch:
    """Reads the Meshcat server's stderr: notices a browser connecting, keeps the pipe drained."""

    def __init__(self, viewer: HandViewer) -> None:
        self.connected = threading.Event()
        proc = getattr(viewer.vis.window, "server_proc", None)
        self._threads = []
        if proc is None:
            return
        for stream, watch in ((proc.stderr, True), (proc.stdout, False)):
            if stream is None:
                continue
            t = threading.Thread(target=self._read, args=(stream, watch), daemon=True)
            t.start()
            self._threads.append(t)

    def _read(self, stream, watch: bool) -> None:  # type: ignore[no-untyped-def]
        with contextlib.suppress(Exception):
            for line in iter(stream.readline, b""):
                if watch and line.startswith(b"opened:"):
                    self.connected.set()


def _sleep_until(deadline: float, clock: Callable[[], float]) -> None:
    delay = deadline - clock()
    if delay > 0:
        time.sleep(delay)


def _force_scale_guess(viewer: HandViewer, sc: Scenario) -> ForceScale:
    # Forces are not known before the run: guess from the contact stiffness and
    # a 5 mm deflection (a held free object: twice its weight or the grasp's
    # smallest squeeze); the stream rescales if the forces grow past it.
    if getattr(sc, "object", None) is not None:
        weight = float(sc.object.mass) * float(np.linalg.norm(sc.plant().gravity_vector))
        squeeze = float(sc.grasp.min_normal_force) if sc.grasp is not None else 0.0
        return ForceScale.for_max_force(2.0 * max(weight, squeeze), 0.25 * viewer._size())
    k = 0.0
    if sc.contact is not None:
        k = float(getattr(sc.contact, "stiffness", 0.0))
    return ForceScale.for_max_force(k * 0.005, 0.25 * viewer._size())


class _Streamer:
    """Sends frames at ``fps``, each ``speed / fps`` simulated seconds apart, paced by wall time."""

    def __init__(
        self,
        viewer: HandViewer,
        *,
        speed: float,
        fps: float,
        max_seconds: float | None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not (speed > 0 and math.isfinite(speed)):
            raise ViewerError(f"speed = {speed!r} must be a positive number")
        if not (fps > 0 and math.isfinite(fps)):
            raise ViewerError(f"fps = {fps!r} must be a positive number")
        self.viewer, self.speed, self.fps = viewer, speed, fps
        self.max_seconds = max_seconds
        self.clock = clock
        self.start = clock()
        self.frames = 0
        self.sim_time = 0.0
        self.cut = False
        self.max_force = 0.0

    def wall(self) -> float:
        return self.clock() - self.start

    def feed(self, piece: SimulationResult, t_origin: float) -> bool:
        """Send the frames that fall in ``piece``; False once ``max_seconds`` is reached."""
        t = piece.t
        viewer = self.viewer
        while True:
            t_sim = t_origin + self.frames * self.speed / self.fps
            if t_sim > t[-1] + 1e-9:
                return True
            due = self.frames / self.fps
            if self.max_seconds is not None and due > self.max_seconds:
                self.cut = True
                return False
            _sleep_until(self.start + due, self.clock)
            i = int(np.clip(np.searchsorted(t, t_sim - 1e-12), 0, len(t) - 1))
            force = piece.contact_force[i]
            frame = None if piece.objects is None else ObjectFrame.at(piece.objects, i)
            if frame is not None:
                force = np.where(frame.touching[:, None], force, 0.0)
            fmax = float(np.linalg.norm(force, axis=1).max(initial=0.0))
            if fmax > self.max_force:
                self.max_force = fmax
                scale = viewer.force_scale
                wanted = ForceScale.for_max_force(fmax, 0.25 * viewer._size())
                if scale is None or wanted.newtons_per_cm > scale.newtons_per_cm:
                    viewer._ensure_arrows(wanted)
            viewer.draw_state(
                piece.q[i],
                forces=force,
                targets=piece.tip_ref[i],
                tips=piece.tip_positions[i],
                object_frame=frame,
            )
            viewer.show_time(float(t[i]))  # the sample's simulated time, as a recorded page
            self.frames += 1
            self.sim_time = float(t[i] - t_origin)


def stream_result(
    viewer: HandViewer,
    result: SimulationResult,
    *,
    speed: float = 1.0,
    fps: float = 30.0,
    max_seconds: float | None = None,
) -> StreamStats:
    """Replay a finished run to a live viewer at real time times ``speed``."""
    viewer.check_result(result)
    viewer.prepare_object(result)
    streamer = _Streamer(viewer, speed=speed, fps=fps, max_seconds=max_seconds)
    done = streamer.feed(result, float(result.t[0]))
    return StreamStats(
        viewer.url, streamer.frames, streamer.sim_time, streamer.wall(), done, result
    )


def stream_scenario(
    scenario_name: str | Scenario,
    speed: float = 1.0,
    open_browser: bool = False,
    max_seconds: float | None = None,
    *,
    fps: float = 30.0,
    duration: float | None = None,
    chunk: float = DEFAULT_CHUNK,
    viewer: HandViewer | None = None,
    wait_for_browser: float = 0.0,
    hold: float = 0.0,
    on_ready: Callable[[str | None], None] | None = None,
    cones: bool = False,
) -> StreamStats:
    """Show a scenario in the browser while it is simulated (e.g. the paper's Test 2).

    Args:
        scenario_name: A built-in scenario (``paper-test2``, ``tripod-grasp``,
            ...), a scenario TOML, or a :class:`Scenario`.
        speed: Playback speed (1 = real time, 0.5 = slow motion).
        open_browser: Open the page in the default browser.
        max_seconds: Stop streaming after this much wall time [s] (None: the
            whole run).
        fps: Frames per second sent to the browser.
        duration: Override the scenario's simulated time [s].
        chunk: Simulated time per simulation chunk [s].
        viewer: A viewer to draw into (live or offline); default a new live
            one, closed at the end.
        wait_for_browser: Wait up to this long [s] for a browser to connect
            before starting (0: start at once).
        hold: Keep the final state on show this long [s] before returning.
        on_ready: Called with the page's URL once the scene is drawn, before
            the run starts.
        cones: Draw friction cones at the free object's touching contacts
            (μ of ``[grasp].friction``, else ``[contact].friction``).

    Returns:
        What was streamed, with the run.
    """
    sc = scenario_name if isinstance(scenario_name, Scenario) else scenario(scenario_name)
    if duration is not None:
        sc = dataclasses.replace(sc, duration=duration)
    own = viewer is None
    if viewer is None:
        viewer = HandViewer(sc.plant(), orientation=sc.orientation, live=True, title=sc.name)
    try:
        watch = _ServerWatch(viewer) if viewer.live else None
        if own or viewer.object is None:  # a given viewer may hold the scene already
            viewer.add_scenario(sc, cones=cones)
        elif cones and viewer.cones is None:
            viewer.add_friction_cones(FrictionCones.from_scenario(sc))
        if sc.noise is not None:
            run: ChunkedRun | None = None
            whole = sc.run()
            pieces: Iterator[SimulationResult] = iter([whole])
            framing = list(whole.q[:: max(1, len(whole.q) // 10)])
        else:
            run = ChunkedRun(sc, chunk=chunk)
            pieces = iter(run)
            ref = run.simulator.reference
            times = np.linspace(0.0, run.duration, 9)
            framing = [run.q0, *ref.sample(times)[0]]
        viewer.frame_camera(framing)
        viewer._ensure_arrows(_force_scale_guess(viewer, sc))
        url = viewer.url
        if url is not None:
            log.info("live view of %s at %s", sc.name, url)
        if open_browser and url is not None:
            webbrowser.open(url, new=2)
        if on_ready is not None:
            on_ready(url)
        if watch is not None and wait_for_browser > 0:
            watch.connected.wait(wait_for_browser)
        streamer = _Streamer(viewer, speed=speed, fps=fps, max_seconds=max_seconds)
        completed = True
        last: SimulationResult | None = None
        for piece in pieces:
            last = piece
            if not streamer.feed(piece, 0.0):
                completed = False
                break
        result = run.result() if run is not None else last
        if hold > 0:
            time.sleep(hold)
        return StreamStats(
            url, streamer.frames, streamer.sim_time, streamer.wall(), completed, result
        )
    finally:
        if own:
            viewer.close()
