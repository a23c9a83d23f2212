"""Step-response metrics of sampled signals (the paper's Test 1, joint step tracking).

The paper reports how well its computed-torque PD loop tracks joint steps but
never defines its metrics; this module fixes the definitions. It is the one
implementation of rise time, settling time and overshoot: the tuning's fitness
(:mod:`multifinger.tuning.fitness`), the paper's results
(:mod:`multifinger.paper`) and the CLI's ``summary.json`` all call it.

Conventions:
    * A signal is given by samples ``y[..., k]`` at strictly increasing times
      ``t[k]`` [s] and is taken to be the piecewise-linear interpolant of those
      samples: every crossing instant is found by linear interpolation between
      the two samples that bracket it.
    * **Vectorised over leading axes**: ``y`` has shape ``(K,)`` (one signal)
      or ``(..., K)`` (a batch: runs, joints, ...; time is the *last* axis);
      ``initial``, ``final`` (and ``scale``) broadcast against ``y.shape[:-1]``.
      One signal gives Python floats, a batch arrays of shape ``y.shape[:-1]``;
      every batch entry equals the metric of that signal alone.
    * The step goes from ``initial`` to ``final`` and is applied at ``t[0]``.
      Falling steps (``final < initial``) are handled through the *progress*
      ``p = (y − initial) / (final − initial)``, which is 0 at ``initial`` and 1
      at ``final`` whatever the step direction.
    * **Never reached is** ``math.inf``: a quantity that does not exist (a level
      never reached, a signal that has not settled by the last sample) is
      ``inf``, never NaN and never a stand-in number. A caller that needs a
      finite score maps it explicitly (the GA's fitness scores the run
      duration); :func:`json_safe` (used by :meth:`StepMetrics.summary`) writes
      it as ``null`` in JSON, which has no infinity.
    * Bad arguments (empty series, mismatched lengths, non-finite samples,
      non-increasing times, ``final == initial``, ...) raise
      :class:`~multifinger.exceptions.ArgumentError` naming the argument (and
      the batch index, e.g. ``final[2]``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multifinger import validation as v
from multifinger.exceptions import ArgumentError

DEFAULT_RISE_LOW: float = 0.1
"""Lower level of the rise time, as a fraction of the step (10 %)."""

DEFAULT_RISE_HIGH: float = 0.9
"""Upper level of the rise time, as a fraction of the step (90 %)."""

DEFAULT_SETTLING_BAND: float = 0.02
"""Half-width of the settling band, as a fraction of the step size (2 %)."""

DEFAULT_STEADY_STATE_WINDOW: float = 0.05
"""Final fraction of the time span averaged by :func:`steady_state_error` (5 %)."""


@dataclass(frozen=True)
class StepMetrics:
    """Metrics of one step response (see the functions of the same names).

    Attributes:
        rise_time: 10–90 % rise time [s]; ``math.inf`` if a level is never reached.
        settling_time: Settling time from ``t[0]`` [s]; ``math.inf`` if the last
            sample is outside the band.

    Each field is a float for one signal, an array of shape ``y.shape[:-1]``
    for a batch (:func:`step_metrics` of a ``(..., K)`` array).
        overshoot_pct: Overshoot beyond ``final`` in the step direction [%] (≥ 0).
        steady_state_error: Mean of ``final − y`` over the end of the record
            [same unit as ``y``].
    """

    rise_time: Any
    settling_time: Any
    overshoot_pct: Any
    steady_state_error: Any

    def to_dict(self) -> dict[str, Any]:
        """Return the metrics as a ``{field name: value}`` dictionary."""
        return asdict(self)

    def summary(self, unit: str = "") -> dict[str, Any]:
        """The metrics for a report or JSON file, keys with their units.

        Keys ``rise_time_s``, ``settling_time_s``, ``overshoot_pct`` and
        ``steady_state_error`` (``steady_state_error_<unit>`` with a ``unit``
        such as ``"rad"``); values through :func:`json_safe` (``inf`` → None,
        arrays → nested lists).
        """
        error_key = f"steady_state_error_{unit}" if unit else "steady_state_error"
        return {
            "rise_time_s": json_safe(self.rise_time),
            "settling_time_s": json_safe(self.settling_time),
            "overshoot_pct": json_safe(self.overshoot_pct),
            error_key: json_safe(self.steady_state_error),
        }


def json_safe(value: Any) -> Any:
    """A metric for JSON: ``inf`` and NaN become None, arrays nested lists of floats/None.

    This is how "never reached" (``inf``, see the module docstring) is written
    to ``results.json`` and ``summary.json``.
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        x = float(arr)
        return x if math.isfinite(x) else None
    return [json_safe(x) for x in arr]


# --------------------------------------------------------------------------- validation
# These helpers are shared with :mod:`multifinger.metrics.grasp`.


def _as_array(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """Return ``value`` as a float array, or raise :class:`ArgumentError` if not numeric."""
    return v.array(value, name, error=ArgumentError)


def _check_finite(name: str, arr: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return ``arr`` if all its entries are finite, else name the first bad one."""
    return v.finite_entries(arr, name, error=ArgumentError)


def _times(t: ArrayLike) -> NDArray[np.float64]:
    """Return ``t`` as a non-empty, finite, strictly increasing 1-D array [s]."""
    return v.sample_times(t, "t", error=ArgumentError)


def _samples(name: str, value: ArrayLike, count: int, ndim: int) -> NDArray[np.float64]:
    """Return ``value`` as a finite array with ``ndim`` axes and ``count`` rows."""
    arr = _as_array(name, value)
    if arr.ndim != ndim or arr.shape[0] != count or (ndim == 2 and arr.shape[1] == 0):
        shape = f"({count},)" if ndim == 1 else f"({count}, n) with n ≥ 1"
        raise ArgumentError(
            name, f"shape {arr.shape}", f"an array of shape {shape}, one row per sample of t"
        )
    return _check_finite(name, arr)


def _signals(name: str, value: ArrayLike, count: int) -> NDArray[np.float64]:
    """Return ``value`` as a finite array of shape ``(..., count)`` (time last)."""
    arr = _as_array(name, value)
    if arr.ndim == 0 or arr.shape[-1] != count:
        raise ArgumentError(
            name,
            f"shape {arr.shape}",
            f"an array of shape ({count},) or (..., {count}): time on the last axis, "
            "one sample per t",
        )
    return _check_finite(name, arr)


def _scalar(name: str, value: Any) -> float:
    """Return ``value`` as a finite float, or raise :class:`ArgumentError`."""
    if np.ndim(value) != 0:
        raise ArgumentError(name, value, "a finite real number (a scalar)")
    return v.number(value, name, valid="a finite real number", error=ArgumentError)


def _level(name: str, value: Any, batch: tuple[int, ...]) -> NDArray[np.float64]:
    """Return a finite ``initial``/``final``/``scale`` broadcast to the batch shape."""
    if np.ndim(value) == 0:
        return np.full(batch, _scalar(name, value))
    arr = _check_finite(name, _as_array(name, value))
    try:
        return np.broadcast_to(arr, batch).astype(np.float64)
    except ValueError:
        raise ArgumentError(
            name, f"shape {arr.shape}", f"a scalar or an array broadcastable to {batch}"
        ) from None


def _index(name: str, batch: tuple[int, ...], flat: int) -> str:
    """``name[i, j]`` of the entry ``flat`` of a batch (``name`` for one signal)."""
    if not batch:
        return name
    return f"{name}[{', '.join(str(int(i)) for i in np.unravel_index(flat, batch))}]"


def _step(
    initial: Any, final: Any, batch: tuple[int, ...]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return ``(initial, final)`` broadcast to the batch; they must differ everywhere."""
    y0 = _level("initial", initial, batch)
    y1 = _level("final", final, batch)
    same = np.flatnonzero(y1 == y0)
    if same.size:
        k = int(same[0])
        x0, x1 = float(y0.flat[k]), float(y1.flat[k])
        raise ArgumentError(
            _index("final", batch, k), x1, f"a value different from initial = {x0!r} (a zero step)"
        )
    return y0, y1


def _out(x: NDArray[np.float64]) -> Any:
    """A float for one signal (a 0-d result), else the array."""
    return float(x) if x.ndim == 0 else x


def _window(value: Any) -> float:
    """Return a tail-window fraction in ``(0, 1]``, or raise :class:`ArgumentError`."""
    window = _scalar("window", value)
    if not 0.0 < window <= 1.0:
        raise ArgumentError("window", value, "a fraction of the time span in (0, 1]")
    return window


def _tail(t: NDArray[np.float64], window: float) -> NDArray[np.bool_]:
    """Mask of the samples in the last ``window`` fraction of the time span.

    The last sample is always selected, so the mask is never empty.
    """
    return (t[-1] - t) <= window * (t[-1] - t[0])


def _first_crossing(t: NDArray[np.float64], s: NDArray[np.float64], level: float) -> Any:
    """First instant [s] at which the piecewise-linear ``s(t)`` reaches ``s ≥ level``.

    ``s`` has shape ``(..., K)``; the result has shape ``s.shape[:-1]`` (a float
    for 1-D ``s``). It is ``t[0]`` where the first sample already satisfies it
    and ``inf`` where no sample does; otherwise the crossing is interpolated
    linearly between the last sample below ``level`` and the first one at or
    above it.
    """
    hits = s >= level
    k = hits.argmax(axis=-1)
    km1 = np.maximum(k - 1, 0)
    s0 = np.take_along_axis(s, km1[..., None], axis=-1)[..., 0]
    s1 = np.take_along_axis(s, k[..., None], axis=-1)[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        fraction = (level - s0) / (s1 - s0)
        out = t[km1] + fraction * (t[k] - t[km1])
    out = np.where(k == 0, t[0], out)
    return _out(np.where(hits.any(axis=-1), out, np.inf))


def _settling(
    t: NDArray[np.float64], y: NDArray[np.float64], final: NDArray, tol: NDArray
) -> NDArray[np.float64]:
    """Settling time from ``t[0]`` of ``y`` (..., K) into ``final ± tol`` (...); inf if not."""
    outside = np.abs(y - final[..., None]) > tol[..., None]
    n = y.shape[-1]
    j = n - 1 - outside[..., ::-1].argmax(axis=-1)
    j1 = np.minimum(j + 1, n - 1)
    yj = np.take_along_axis(y, j[..., None], axis=-1)[..., 0]
    yj1 = np.take_along_axis(y, j1[..., None], axis=-1)[..., 0]
    edge = final + np.copysign(tol, yj - final)
    with np.errstate(divide="ignore", invalid="ignore"):
        fraction = (yj - edge) / (yj - yj1)
        out = t[j] + fraction * (t[j1] - t[j]) - t[0]
    out = np.where(j == n - 1, np.inf, out)
    return np.where(outside.any(axis=-1), out, 0.0)


# --------------------------------------------------------------------------- metrics


def rise_time(
    t: ArrayLike,
    y: ArrayLike,
    initial: ArrayLike,
    final: ArrayLike,
    low: float = DEFAULT_RISE_LOW,
    high: float = DEFAULT_RISE_HIGH,
) -> Any:
    """Return the ``low``–``high`` (default 10–90 %) rise time of step responses [s].

    Definition: ``t_high − t_low``, where ``t_L`` is the first instant at which
    the progress ``p = (y − initial) / (final − initial)`` reaches ``L``,
    interpolated linearly between samples (``t[0]`` if ``p[0] ≥ L`` already).
    Using the progress makes the definition work for falling steps too.

    Args:
        t: Sample times, shape ``(K,)``, strictly increasing [s].
        y: Samples of the responses, shape ``(K,)`` or ``(..., K)`` [any unit].
        initial: Value before the step [unit of ``y``], broadcast to ``y.shape[:-1]``.
        final: Commanded value after the step [unit of ``y``], broadcast like
            ``initial``; must differ from ``initial``.
        low: Lower level as a fraction of the step, ``0 ≤ low < high``.
        high: Upper level as a fraction of the step, ``low < high ≤ 1``.

    Returns:
        The rise time [s] (≥ 0), ``math.inf`` where either level is never
        reached: a float for one signal, an array of shape ``y.shape[:-1]``.

    Raises:
        ArgumentError: On bad arguments (see the module docstring),
            ``final == initial`` or levels outside ``0 ≤ low < high ≤ 1``.
    """
    tt = _times(t)
    yy = _signals("y", y, tt.size)
    y0, y1 = _step(initial, final, yy.shape[:-1])
    lo = _scalar("low", low)
    hi = _scalar("high", high)
    if not 0.0 <= lo < 1.0:
        raise ArgumentError("low", low, "a fraction of the step in [0, 1), below high")
    if not lo < hi <= 1.0:
        raise ArgumentError("high", high, f"a fraction of the step in (low = {lo!r}, 1]")
    progress = (yy - y0[..., None]) / (y1 - y0)[..., None]
    t_low = np.asarray(_first_crossing(tt, progress, lo))
    t_high = np.asarray(_first_crossing(tt, progress, hi))
    with np.errstate(invalid="ignore"):  # inf - inf where neither level is reached
        rise = np.where(np.isinf(t_high), np.inf, t_high - t_low)  # t_high finite: t_low too
    return _out(rise)


def settling_time(
    t: ArrayLike,
    y: ArrayLike,
    initial: ArrayLike,
    final: ArrayLike,
    band: float = DEFAULT_SETTLING_BAND,
    *,
    scale: ArrayLike | None = None,
) -> Any:
    """Return the settling time of step responses, measured from ``t[0]`` [s].

    Definition: the instant after which ``|y − final| ≤ band · scale`` holds
    until the end of the record, with ``scale = |final − initial|`` by default.
    It is found from the last sample outside the band, interpolated linearly
    to the point where the signal crosses back into the band (onto the band
    edge on the side that sample was on).

    Args:
        t: Sample times, shape ``(K,)``, strictly increasing [s].
        y: Samples of the responses, shape ``(K,)`` or ``(..., K)`` [any unit].
        initial: Value before the step [unit of ``y``], broadcast to ``y.shape[:-1]``.
        final: Commanded value after the step [unit of ``y``], broadcast like
            ``initial``; must differ from ``initial`` unless ``scale`` is given.
        band: Half-width of the band as a fraction of ``scale`` (default 2 %), > 0.
        scale: Size the band is a fraction of [unit of ``y``], > 0, broadcast
            like ``initial`` (default ``|final − initial|``). With a ``scale``
            a signal that must *hold* (``final == initial``) can be measured.

    Returns:
        The settling time [s]: ``0.0`` where every sample is inside the band,
        ``math.inf`` where the last sample is outside it (not settled in the
        record); a float for one signal, an array of shape ``y.shape[:-1]``.

    Raises:
        ArgumentError: On bad arguments (see the module docstring),
            ``final == initial`` without a ``scale``, ``band ≤ 0`` or ``scale ≤ 0``.
    """
    tt = _times(t)
    yy = _signals("y", y, tt.size)
    batch = yy.shape[:-1]
    if scale is None:
        y0, y1 = _step(initial, final, batch)
        size = np.abs(y1 - y0)
    else:
        _level("initial", initial, batch)
        y1 = _level("final", final, batch)
        size = _level("scale", scale, batch)
        if np.any(size <= 0.0):
            k = int(np.flatnonzero(size <= 0.0)[0])
            raise ArgumentError(_index("scale", batch, k), float(size.flat[k]), "a size > 0")
    width = _scalar("band", band)
    if width <= 0.0:
        raise ArgumentError("band", band, "a positive fraction of the step size")
    return _out(_settling(tt, yy, y1, width * size))


def overshoot_pct(y: ArrayLike, initial: ArrayLike, final: ArrayLike) -> Any:
    """Return the overshoot of step responses beyond their final value [%].

    Definition: ``100 · max(0, max_k (y[k] − final) · sign(final − initial)) /
    |final − initial|``: only excursions past ``final`` in the step direction
    count, so a falling step overshoots when it goes below ``final``. The
    maximum is over the samples (no interpolation, which could not raise it).

    Args:
        y: Samples of the responses, shape ``(K,)`` or ``(..., K)``, ``K ≥ 1``
            [any unit].
        initial: Value before the step [unit of ``y``], broadcast to ``y.shape[:-1]``.
        final: Commanded value after the step [unit of ``y``], broadcast like
            ``initial``; must differ from ``initial``.

    Returns:
        The overshoot [%], ≥ 0: a float for one signal, an array of shape
        ``y.shape[:-1]``.

    Raises:
        ArgumentError: If ``y`` is empty or not finite, or ``final == initial``.
    """
    yy = _as_array("y", y)
    if yy.ndim == 0 or yy.size == 0:
        raise ArgumentError("y", f"shape {yy.shape}", "a non-empty array of samples (..., K)")
    _check_finite("y", yy)
    y0, y1 = _step(initial, final, yy.shape[:-1])
    excess = np.max((yy - y1[..., None]) * np.sign(y1 - y0)[..., None], axis=-1)
    return _out(100.0 * np.maximum(excess, 0.0) / np.abs(y1 - y0))


def steady_state_error(
    t: ArrayLike,
    y: ArrayLike,
    final: ArrayLike,
    window: float = DEFAULT_STEADY_STATE_WINDOW,
) -> Any:
    """Return the steady-state error ``final − y`` averaged over the end of the record.

    Definition: the mean of ``final − y[k]`` over the samples with
    ``t[k] ≥ t[-1] − window · (t[-1] − t[0])`` (the last ``window`` fraction of
    the time span; the last sample always counts, so at least one sample is used).
    The sign is kept: positive means ``y`` ends below ``final``.

    Args:
        t: Sample times, shape ``(K,)``, strictly increasing [s].
        y: Samples of the responses, shape ``(K,)`` or ``(..., K)`` [any unit].
        final: Commanded value after the step [unit of ``y``], broadcast to
            ``y.shape[:-1]``.
        window: Averaged fraction of the time span, in ``(0, 1]`` (default 5 %).

    Returns:
        The signed mean error [unit of ``y``]: a float for one signal, an
        array of shape ``y.shape[:-1]``.

    Raises:
        ArgumentError: On bad arguments (see the module docstring) or ``window``
            outside ``(0, 1]``.
    """
    tt = _times(t)
    yy = _signals("y", y, tt.size)
    y1 = _level("final", final, yy.shape[:-1])
    mask = _tail(tt, _window(window))
    # contiguous rows: each batch entry is summed as its signal alone would be
    return _out(np.mean(np.ascontiguousarray(y1[..., None] - yy[..., mask]), axis=-1))


def step_metrics(
    t: ArrayLike,
    y: ArrayLike,
    initial: ArrayLike,
    final: ArrayLike,
    *,
    band: float = DEFAULT_SETTLING_BAND,
    low: float = DEFAULT_RISE_LOW,
    high: float = DEFAULT_RISE_HIGH,
    window: float = DEFAULT_STEADY_STATE_WINDOW,
) -> StepMetrics:
    """Return all the step-response metrics of one signal or a batch of them.

    Args:
        t: Sample times, shape ``(K,)``, strictly increasing [s].
        y: Samples of the responses, shape ``(K,)`` or ``(..., K)`` [any unit].
        initial: Value before the step [unit of ``y``], broadcast to ``y.shape[:-1]``.
        final: Commanded value after the step [unit of ``y``], broadcast like
            ``initial``; must differ from ``initial``.
        band: Settling band, see :func:`settling_time`.
        low: Lower rise level, see :func:`rise_time`.
        high: Upper rise level, see :func:`rise_time`.
        window: Steady-state window, see :func:`steady_state_error`.

    Returns:
        The :class:`StepMetrics` of the responses (floats for one signal,
        arrays of shape ``y.shape[:-1]`` for a batch).

    Raises:
        ArgumentError: On bad arguments (see the individual functions).
    """
    return StepMetrics(
        rise_time=rise_time(t, y, initial, final, low, high),
        settling_time=settling_time(t, y, initial, final, band),
        overshoot_pct=overshoot_pct(y, initial, final),
        steady_state_error=steady_state_error(t, y, final, window),
    )


def _per_channel(name: str, value: Any, count: int) -> NDArray[np.float64]:
    """Return a scalar or a ``(count,)`` array as a finite ``(count,)`` array."""
    arr = _as_array(name, value)
    if arr.ndim == 0:
        arr = np.full(count, float(arr))
    if arr.shape != (count,):
        raise ArgumentError(name, f"shape {arr.shape}", f"a scalar or an array of shape ({count},)")
    return _check_finite(name, arr)


def step_metrics_per_channel(
    t: ArrayLike,
    y: ArrayLike,
    initial: ArrayLike,
    final: ArrayLike,
    *,
    band: float = DEFAULT_SETTLING_BAND,
    low: float = DEFAULT_RISE_LOW,
    high: float = DEFAULT_RISE_HIGH,
    window: float = DEFAULT_STEADY_STATE_WINDOW,
) -> list[StepMetrics]:
    """Return the step-response metrics of each column of a vector signal.

    Args:
        t: Sample times, shape ``(K,)``, strictly increasing [s].
        y: Samples, shape ``(K, n)``: column ``j`` is channel ``j`` (e.g. joint ``j``).
        initial: Values before the step, a scalar (shared) or shape ``(n,)``.
        final: Commanded values after the step, a scalar or shape ``(n,)``; each
            must differ from its ``initial``.
        band: Settling band, see :func:`settling_time`.
        low: Lower rise level, see :func:`rise_time`.
        high: Upper rise level, see :func:`rise_time`.
        window: Steady-state window, see :func:`steady_state_error`.

    Returns:
        One :class:`StepMetrics` per channel, in column order.

    Raises:
        ArgumentError: On bad arguments; a per-channel error has its field prefixed
            with ``channel[j].``.
    """
    tt = _times(t)
    yy = _samples("y", y, tt.size, 2)
    count = yy.shape[1]
    starts = _per_channel("initial", initial, count)
    ends = _per_channel("final", final, count)
    out = []
    for j in range(count):
        try:
            metrics = step_metrics(
                tt, yy[:, j], starts[j], ends[j], band=band, low=low, high=high, window=window
            )
        except ArgumentError as err:
            raise ArgumentError(f"channel[{j}].{err.name}", err.value, err.valid) from None
        out.append(metrics)
    return out


__all__ = [
    "DEFAULT_RISE_HIGH",
    "DEFAULT_RISE_LOW",
    "DEFAULT_SETTLING_BAND",
    "DEFAULT_STEADY_STATE_WINDOW",
    "StepMetrics",
    "json_safe",
    "overshoot_pct",
    "rise_time",
    "settling_time",
    "steady_state_error",
    "step_metrics",
    "step_metrics_per_channel",
]
