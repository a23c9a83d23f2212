"""Step-response metrics of sampled signals (the paper's Test 1, joint step tracking).

The paper reports how well its computed-torque PD loop tracks joint steps but
never defines its metrics; this module fixes the definitions.

Conventions:
    * A signal is given by samples ``y[k]`` at strictly increasing times ``t[k]``
      [s] and is taken to be the piecewise-linear interpolant of those samples:
      every crossing instant is found by linear interpolation between the two
      samples that bracket it.
    * The step goes from ``initial`` to ``final`` and is applied at ``t[0]``.
      Falling steps (``final < initial``) are handled through the *progress*
      ``p = (y − initial) / (final − initial)``, which is 0 at ``initial`` and 1
      at ``final`` whatever the step direction.
    * A quantity that does not exist (a level never reached, a signal that has
      not settled by the last sample) is ``math.inf``. No function returns NaN.
    * Bad arguments (empty series, mismatched lengths, non-finite samples,
      non-increasing times, ``final == initial``, ...) raise
      :class:`~multifinger.exceptions.ArgumentError`.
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
        overshoot_pct: Overshoot beyond ``final`` in the step direction [%] (≥ 0).
        steady_state_error: Mean of ``final − y`` over the end of the record
            [same unit as ``y``].
    """

    rise_time: float
    settling_time: float
    overshoot_pct: float
    steady_state_error: float

    def to_dict(self) -> dict[str, float]:
        """Return the metrics as a ``{field name: value}`` dictionary."""
        return asdict(self)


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


def _scalar(name: str, value: Any) -> float:
    """Return ``value`` as a finite float, or raise :class:`ArgumentError`."""
    if np.ndim(value) != 0:
        raise ArgumentError(name, value, "a finite real number (a scalar)")
    return v.number(value, name, valid="a finite real number", error=ArgumentError)


def _window(value: Any) -> float:
    """Return a tail-window fraction in ``(0, 1]``, or raise :class:`ArgumentError`."""
    window = _scalar("window", value)
    if not 0.0 < window <= 1.0:
        raise ArgumentError("window", value, "a fraction of the time span in (0, 1]")
    return window


def _step(initial: Any, final: Any) -> tuple[float, float]:
    """Return ``(initial, final)`` as floats; they must differ."""
    y0 = _scalar("initial", initial)
    y1 = _scalar("final", final)
    if y1 == y0:
        raise ArgumentError("final", y1, f"a value different from initial = {y0!r} (a zero step)")
    return y0, y1


def _tail(t: NDArray[np.float64], window: float) -> NDArray[np.bool_]:
    """Mask of the samples in the last ``window`` fraction of the time span.

    The last sample is always selected, so the mask is never empty.
    """
    return (t[-1] - t) <= window * (t[-1] - t[0])


def _first_crossing(t: NDArray[np.float64], s: NDArray[np.float64], level: float) -> float:
    """First instant [s] at which the piecewise-linear ``s(t)`` reaches ``s ≥ level``.

    Returns ``t[0]`` if the first sample already satisfies it and ``math.inf`` if
    no sample does; otherwise the crossing is interpolated linearly between the
    last sample below ``level`` and the first one at or above it.
    """
    hits = np.flatnonzero(s >= level)
    if hits.size == 0:
        return math.inf
    k = int(hits[0])
    if k == 0:
        return float(t[0])
    fraction = (level - s[k - 1]) / (s[k] - s[k - 1])
    return float(t[k - 1] + fraction * (t[k] - t[k - 1]))


# --------------------------------------------------------------------------- metrics


def rise_time(
    t: ArrayLike,
    y: ArrayLike,
    initial: float,
    final: float,
    low: float = DEFAULT_RISE_LOW,
    high: float = DEFAULT_RISE_HIGH,
) -> float:
    """Return the ``low``–``high`` (default 10–90 %) rise time of a step response [s].

    Definition: ``t_high − t_low``, where ``t_L`` is the first instant at which
    the progress ``p = (y − initial) / (final − initial)`` reaches ``L``,
    interpolated linearly between samples (``t[0]`` if ``p[0] ≥ L`` already).
    Using the progress makes the definition work for falling steps too.

    Args:
        t: Sample times, shape ``(K,)``, strictly increasing [s].
        y: Samples of the response, shape ``(K,)`` [any unit].
        initial: Value before the step [unit of ``y``].
        final: Commanded value after the step [unit of ``y``]; must differ from
            ``initial``.
        low: Lower level as a fraction of the step, ``0 ≤ low < high``.
        high: Upper level as a fraction of the step, ``low < high ≤ 1``.

    Returns:
        The rise time [s] (≥ 0), or ``math.inf`` if either level is never reached.

    Raises:
        ArgumentError: On bad arguments (see the module docstring), ``final == initial``
            or levels outside ``0 ≤ low < high ≤ 1``.
    """
    tt = _times(t)
    yy = _samples("y", y, tt.size, 1)
    y0, y1 = _step(initial, final)
    lo = _scalar("low", low)
    hi = _scalar("high", high)
    if not 0.0 <= lo < 1.0:
        raise ArgumentError("low", low, "a fraction of the step in [0, 1), below high")
    if not lo < hi <= 1.0:
        raise ArgumentError("high", high, f"a fraction of the step in (low = {lo!r}, 1]")
    progress = (yy - y0) / (y1 - y0)
    t_low = _first_crossing(tt, progress, lo)
    t_high = _first_crossing(tt, progress, hi)
    if math.isinf(t_high):  # t_high finite implies t_low finite
        return math.inf
    return t_high - t_low


def settling_time(
    t: ArrayLike,
    y: ArrayLike,
    initial: float,
    final: float,
    band: float = DEFAULT_SETTLING_BAND,
) -> float:
    """Return the settling time of a step response, measured from ``t[0]`` [s].

    Definition: the instant after which ``|y − final| ≤ band · |final − initial|``
    holds until the end of the record. It is found from the last sample outside
    the band, interpolated linearly to the point where the signal crosses back
    into the band (onto the band edge on the side that sample was on).

    Args:
        t: Sample times, shape ``(K,)``, strictly increasing [s].
        y: Samples of the response, shape ``(K,)`` [any unit].
        initial: Value before the step [unit of ``y``]; sets the band width.
        final: Commanded value after the step [unit of ``y``]; must differ from
            ``initial``.
        band: Half-width of the band as a fraction of ``|final − initial|``
            (default 2 %), > 0.

    Returns:
        The settling time [s]: ``0.0`` if every sample is inside the band,
        ``math.inf`` if the last sample is outside it (not settled in the record).

    Raises:
        ArgumentError: On bad arguments (see the module docstring), ``final == initial``
            or ``band ≤ 0``.
    """
    tt = _times(t)
    yy = _samples("y", y, tt.size, 1)
    y0, y1 = _step(initial, final)
    width = _scalar("band", band)
    if width <= 0.0:
        raise ArgumentError("band", band, "a positive fraction of the step size")
    tol = width * abs(y1 - y0)
    outside = np.flatnonzero(np.abs(yy - y1) > tol)
    if outside.size == 0:
        return 0.0
    j = int(outside[-1])
    if j == tt.size - 1:
        return math.inf
    edge = y1 + math.copysign(tol, yy[j] - y1)
    fraction = (yy[j] - edge) / (yy[j] - yy[j + 1])
    return float(tt[j] + fraction * (tt[j + 1] - tt[j]) - tt[0])


def overshoot_pct(y: ArrayLike, initial: float, final: float) -> float:
    """Return the overshoot of a step response beyond its final value [%].

    Definition: ``100 · max(0, max_k (y[k] − final) · sign(final − initial)) /
    |final − initial|``: only excursions past ``final`` in the step direction
    count, so a falling step overshoots when it goes below ``final``. The
    maximum is over the samples (no interpolation, which could not raise it).

    Args:
        y: Samples of the response, shape ``(K,)``, ``K ≥ 1`` [any unit].
        initial: Value before the step [unit of ``y``].
        final: Commanded value after the step [unit of ``y``]; must differ from
            ``initial``.

    Returns:
        The overshoot [%], ≥ 0.

    Raises:
        ArgumentError: If ``y`` is empty, not 1-D or not finite, or ``final == initial``.
    """
    yy = _as_array("y", y)
    if yy.ndim != 1 or yy.size == 0:
        raise ArgumentError("y", f"shape {yy.shape}", "a non-empty 1-D array of samples")
    _check_finite("y", yy)
    y0, y1 = _step(initial, final)
    excess = float(np.max((yy - y1) * math.copysign(1.0, y1 - y0)))
    return 100.0 * max(0.0, excess) / abs(y1 - y0)


def steady_state_error(
    t: ArrayLike,
    y: ArrayLike,
    final: float,
    window: float = DEFAULT_STEADY_STATE_WINDOW,
) -> float:
    """Return the steady-state error ``final − y`` averaged over the end of the record.

    Definition: the mean of ``final − y[k]`` over the samples with
    ``t[k] ≥ t[-1] − window · (t[-1] − t[0])`` (the last ``window`` fraction of
    the time span; the last sample always counts, so at least one sample is used).
    The sign is kept: positive means ``y`` ends below ``final``.

    Args:
        t: Sample times, shape ``(K,)``, strictly increasing [s].
        y: Samples of the response, shape ``(K,)`` [any unit].
        final: Commanded value after the step [unit of ``y``].
        window: Averaged fraction of the time span, in ``(0, 1]`` (default 5 %).

    Returns:
        The signed mean error [unit of ``y``].

    Raises:
        ArgumentError: On bad arguments (see the module docstring) or ``window``
            outside ``(0, 1]``.
    """
    tt = _times(t)
    yy = _samples("y", y, tt.size, 1)
    y1 = _scalar("final", final)
    mask = _tail(tt, _window(window))
    return float(np.mean(y1 - yy[mask]))


def step_metrics(
    t: ArrayLike,
    y: ArrayLike,
    initial: float,
    final: float,
    *,
    band: float = DEFAULT_SETTLING_BAND,
    low: float = DEFAULT_RISE_LOW,
    high: float = DEFAULT_RISE_HIGH,
    window: float = DEFAULT_STEADY_STATE_WINDOW,
) -> StepMetrics:
    """Return all the step-response metrics of one signal.

    Args:
        t: Sample times, shape ``(K,)``, strictly increasing [s].
        y: Samples of the response, shape ``(K,)`` [any unit].
        initial: Value before the step [unit of ``y``].
        final: Commanded value after the step [unit of ``y``]; must differ from
            ``initial``.
        band: Settling band, see :func:`settling_time`.
        low: Lower rise level, see :func:`rise_time`.
        high: Upper rise level, see :func:`rise_time`.
        window: Steady-state window, see :func:`steady_state_error`.

    Returns:
        The :class:`StepMetrics` of the response.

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
    "overshoot_pct",
    "rise_time",
    "settling_time",
    "steady_state_error",
    "step_metrics",
    "step_metrics_per_channel",
]
