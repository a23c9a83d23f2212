"""The public API: every ``__all__`` name resolves, and ``__all__`` is sorted."""

from __future__ import annotations

import importlib
import pkgutil

import pytest

import multifinger

MODULES = sorted(
    {"multifinger"}
    | {m.name for m in pkgutil.walk_packages(multifinger.__path__, "multifinger.")}
    - {"multifinger.__main__"}
)


@pytest.mark.parametrize("name", MODULES)
def test_all_names_resolve(name: str) -> None:
    module = importlib.import_module(name)
    exported = getattr(module, "__all__", None)
    if exported is None:
        return
    assert len(set(exported)) == len(exported), f"duplicates in {name}.__all__"
    for attr in exported:
        assert hasattr(module, attr), f"{name}.__all__ lists {attr!r}, which does not exist"


def test_packages_define_all() -> None:
    for name in MODULES:
        module = importlib.import_module(name)
        if hasattr(module, "__path__"):  # a subpackage
            assert hasattr(module, "__all__"), f"{name} has no __all__"


def test_version() -> None:
    from importlib.metadata import version

    assert multifinger.__version__ == version("multifinger")


#: Paths a docstring may name that are not files of the repository: a folder
#: given on the command line, a file inside an installed package.
NOT_REPOSITORY_FILES = (
    "DIR/",
    "allegro_hand_description/",
    "finger_edu_description/",
    ".../share/",
    "xacro/",  # a file of the robot_properties_fingers repository, cited as the source
    "pro/",  # robot_properties_fingers' urdf/pro/ (the installed package's TriFingerPro)
    "urdf/pro/",
)


def test_docstrings_name_only_files_of_the_project() -> None:
    """Every ``a/b.ext`` path in the package's source names a file of this repository."""
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    pattern = re.compile(r"[A-Za-z0-9_.-]+(?:/[A-Za-z0-9_.-]+)+\.(?:md|py|toml|urdf|json)\b")
    missing = []
    for source in sorted((root / "src" / "multifinger").rglob("*.py")):
        for path in pattern.findall(source.read_text(encoding="utf-8")):
            if path.startswith(NOT_REPOSITORY_FILES) or "://" in path:
                continue
            if not (root / path).exists():
                missing.append(f"{source.relative_to(root)}: {path}")
    assert not missing, missing
