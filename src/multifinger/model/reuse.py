"""Hand models built once per batch of runs instead of once per run.

A campaign's worker runs its cases one after the other, and every case of a
scenario builds the same hand: :func:`~multifinger.model.resolve_hand`
(Pinocchio's model from the generated URDF, about 5 ms) and the finger
links' capsules (:meth:`~multifinger.simulation.link_contacts.LinkContacts.of`,
two URDF strings and a collision model, about 7 ms), against a few ms of
simulation for a run that drops its object early. Inside
:func:`reusing_models` both are built once and handed to every later run
that asks for the same hand.

Sharing is safe only for runs that do not overlap in time: a
:class:`~multifinger.model.HandModel` carries Pinocchio's ``Data`` and the
persistent Jacobian buffers a simulator steps in place. Each run overwrites
them from its own state before reading them (the mass matrix's lower
triangle, which ``crba`` leaves as it found it, is never read), so a run's
numbers are the same bit for bit with a fresh or a reused hand
(tests/test_campaign_reuse.py checks a campaign chunk). Outside the context
nothing is cached, so simulators a user holds side by side never share one.
The context is per thread (a :class:`contextvars.ContextVar`).
"""

from __future__ import annotations

import contextlib
import contextvars
import threading
from collections.abc import Callable, Hashable, Iterator
from typing import Any, TypeVar

T = TypeVar("T")

_REUSE: contextvars.ContextVar[dict[Hashable, Any] | None] = contextvars.ContextVar(
    "multifinger_reused_models", default=None
)


@contextlib.contextmanager
def reusing_models() -> Iterator[None]:
    """Within the block, each hand (and its link capsules) is built once, then reused.

    For runs taken one after the other (a campaign's chunk of cases, a
    tuner's evaluations in one process); nested blocks share the outer cache.
    """
    if _REUSE.get() is not None:
        yield
        return
    token = _REUSE.set({})
    try:
        yield
    finally:
        _REUSE.reset(token)


#: Each thread's caches of :func:`separate_models`, by slot. Unlike
#: :func:`reusing_models`' cache they outlive the block: a campaign worker's
#: next chunk finds slot p's hand built (a hand and its link capsules cost
#: ~8 ms, as much as a short run). At most :data:`SLOT_ENTRIES` per slot.
_SLOTS = threading.local()
SLOT_ENTRIES = 16


@contextlib.contextmanager
def separate_models(slot: Hashable) -> Iterator[None]:
    """Within :func:`reusing_models`, models built here belong to ``slot``.

    A lockstep batch (:mod:`multifinger.simulation.lockstep`) steps P runs
    at once, so they must not share a hand: run p of every batch builds in
    slot p, and reuses only what slot p's earlier runs built (they are over
    by then; the slots of a thread are kept from one block to the next, see
    :data:`_SLOTS`). Outside :func:`reusing_models` it does nothing (nothing
    is shared there).
    """
    if _REUSE.get() is None:
        yield
        return
    slots = getattr(_SLOTS, "caches", None)
    if slots is None:
        slots = _SLOTS.caches = {}
    cache = slots.setdefault(slot, {})
    while len(cache) > SLOT_ENTRIES:  # the oldest first: a long-lived worker stays bounded
        cache.pop(next(iter(cache)))
    token = _REUSE.set(cache)
    try:
        yield
    finally:
        _REUSE.reset(token)


def reused(key: Hashable, build: Callable[[], T], *, owner: object = None) -> T:
    """``build()``, or inside :func:`reusing_models` the object built for ``key`` before.

    Args:
        key: What identifies the object (hashable; include everything ``build`` reads).
        build: Makes the object.
        owner: An object the result belongs to (e.g. the hand a set of link
            capsules was made for). The entry is reused only for that very
            object (``is``), which the cache keeps alive, so a key that holds
            ``id(owner)`` never meets a recycled id.
    """
    cache = _REUSE.get()
    if cache is None:
        return build()
    found = cache.get(key)
    if found is not None and found[0] is owner:
        return found[1]  # type: ignore[no-any-return]
    made = build()
    cache[key] = (owner, made)
    return made


def reusing() -> bool:
    """Whether a :func:`reusing_models` block is active in this thread."""
    return _REUSE.get() is not None


__all__ = ["reused", "reusing", "reusing_models", "separate_models"]
