"""See a hand in the browser: Meshcat views, offline pages, live streaming.

* :class:`HandViewer` — the hand (through Pinocchio's ``MeshcatVisualizer``),
  the object (fixed, or free at its recorded pose), fingertip targets, contact
  points, force arrows, friction cones and the ground; ``play`` a run as an
  animation; ``to_html`` gives one standalone page.
* :mod:`multifinger.viz.live` — serve the scene on localhost and stream a
  running simulation (:func:`stream_scenario`).
* :mod:`multifinger.viz.browser` — headless-Chromium screenshots of a page.
* :mod:`multifinger.viz.cli` — the ``multifinger view`` subcommand.

Uses ``meshcat`` (a core dependency). The names below are
imported on first use, so ``import multifinger.viz.cli`` (the command-line
parser) stays cheap.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "ALLEGRO_PALM_UP": "multifinger.viz.viewer",
    "ForceScale": "multifinger.viz.viewer",
    "FrictionCones": "multifinger.viz.object_view",
    "GroundView": "multifinger.viz.object_view",
    "ObjectFrame": "multifinger.viz.object_view",
    "HandViewer": "multifinger.viz.viewer",
    "ViewObject": "multifinger.viz.viewer",
    "ViewerError": "multifinger.viz._errors",
    "hand_and_urdf": "multifinger.viz.viewer",
    "visual_model": "multifinger.viz.viewer",
    "ChunkedRun": "multifinger.viz.live",
    "StreamStats": "multifinger.viz.live",
    "stream_result": "multifinger.viz.live",
    "stream_scenario": "multifinger.viz.live",
    "screenshot": "multifinger.viz.browser",
    "find_chromium": "multifinger.viz.browser",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'multifinger.viz' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
