"""Generated URDFs: valid, named by contract, physically sound, committed fresh."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from lxml import etree

from multifinger.exceptions import ModelError
from multifinger.spec import load_spec, preset
from multifinger.urdf import ROOT_LINK, urdf_differences, urdf_string, validate_urdf

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = {"paper": "two_finger_paper", "three": "three_finger", "five": "five_finger"}


@pytest.mark.parametrize("key", ROBOTS)
def test_urdf_is_valid_for_yourdfpy(key: str) -> None:
    urdf = validate_urdf(urdf_string(preset(key)))
    assert urdf.base_link == ROOT_LINK


@pytest.mark.parametrize("key", ROBOTS)
def test_names_are_the_public_contract(key: str) -> None:
    spec = preset(key)
    root = etree.fromstring(urdf_string(spec).encode())
    revolute = [j.get("name") for j in root.iter("joint") if j.get("type") == "revolute"]
    n = spec.n_fingers
    assert revolute == [f"f{i}_{s}" for i in range(1, n + 1) for s in ("mcp", "pip", "dip")]
    links = {link.get("name") for link in root.iter("link")}
    assert {f"f{i}_tip" for i in range(1, n + 1)} <= links
    model = pin.buildModelFromXML(urdf_string(spec))
    assert [model.names[j] for j in range(1, model.njoints)] == revolute
    frames = {f.name for f in model.frames}
    assert {f"f{i}_tip" for i in range(1, n + 1)} <= frames
    for j in root.iter("joint"):
        if j.get("type") == "revolute":
            assert [float(x) for x in j.find("axis").get("xyz").split()] == [0.0, 0.0, 1.0]


@pytest.mark.parametrize("key", ROBOTS)
def test_moving_links_have_mass_and_valid_inertia(key: str) -> None:
    root = etree.fromstring(urdf_string(preset(key)).encode())
    children = {j.find("child").get("link"): j.get("type") for j in root.iter("joint")}
    for link in root.iter("link"):
        name = link.get("name")
        inertial = link.find("inertial")
        if children.get(name) == "revolute":
            assert inertial is not None, name
            assert float(inertial.find("mass").get("value")) > 0.0
        if inertial is None:
            assert children.get(name) == "fixed", f"{name} has no inertia but moves"
            continue
        i = inertial.find("inertia")
        t = np.array(
            [
                [float(i.get("ixx")), float(i.get("ixy")), float(i.get("ixz"))],
                [float(i.get("ixy")), float(i.get("iyy")), float(i.get("iyz"))],
                [float(i.get("ixz")), float(i.get("iyz")), float(i.get("izz"))],
            ]
        )
        a, b, c = np.linalg.eigvalsh(t)
        assert a > 0 and a + b >= c, name


@pytest.mark.parametrize("key", ROBOTS)
def test_committed_robot_folder_is_fresh(key: str) -> None:
    """robots/<name>/ holds the preset's TOML and the URDF generated from it."""
    folder = ROOT / "robots" / ROBOTS[key]
    spec = load_spec(folder / f"{ROBOTS[key]}.toml")
    assert spec == preset(key)
    committed = (folder / f"{ROBOTS[key]}.urdf").read_text(encoding="utf-8")
    # as documents, numbers to 1e-9 (not bytes: the last digit is the processor's)
    assert urdf_differences(urdf_string(spec), committed) == [], (
        f"{folder.name}.urdf is stale: regenerate it with "
        f"multifinger urdf robots/{folder.name}/{folder.name}.toml -o "
        f"robots/{folder.name}/{folder.name}.urdf"
    )
    assert (folder / "README.md").is_file()


def test_generation_is_deterministic() -> None:
    assert urdf_string(preset("five")) == urdf_string(preset("five"))


def test_visuals_match_the_spec_geometry() -> None:
    spec = preset("paper")
    root = etree.fromstring(urdf_string(spec).encode())
    box = root.find("link[@name='palm']/visual/geometry/box")
    assert [float(x) for x in box.get("size").split()] == [0.07, 0.1, 0.05]
    cyl = root.find("link[@name='f1_proximal']/visual/geometry/cylinder")
    assert float(cyl.get("length")) == 0.05
    sphere = root.find("link[@name='f2_distal']/visual/geometry/sphere")
    assert float(sphere.get("radius")) == spec.fingers[1].tip_radius


def test_validate_urdf_rejects_broken_xml() -> None:
    with pytest.raises(ModelError, match="yourdfpy"):
        validate_urdf("<robot name='x'><link name='a'/><joint name='j' type='revolute'>")
