r"""Physical plausibility of a URDF's masses and inertias, checked on the file.

Pinocchio's C++ URDF parser accepts ``<mass value="nan"/>`` with a few lines
of warnings on stderr and silently drops that link's inertia; MuJoCo refuses
inertias that break the triangle inequality. :func:`check_urdf_inertials`
reads the ``<inertial>`` elements itself, before Pinocchio sees the file, and
raises one :class:`~multifinger.exceptions.URDFInertialError` naming the link,
the value and the rule.

Rules (see ``docs/model.md``):

* a link without ``<inertial>`` is massless (allowed: frames, fingertips);
* a link with ``<inertial>`` has a finite mass > 0 and six finite inertia
  values;
* its inertia tensor is positive definite;
* its principal moments satisfy the triangle inequality
  :math:`I_a + I_b \ge I_c` (relative tolerance :data:`TRIANGLE_TOLERANCE`).

The last two are *plausibility* rules that real vendor files break (the
Allegro hand of example-robot-data breaks the triangle inequality on four
links), so :meth:`~multifinger.model.HandModel.from_urdf` loads such a file
with one warning per link (logged on the ``multifinger.model`` logger) unless
told ``implausible_inertia="error"``. Non-finite values, a mass <= 0
and a tensor with a negative principal moment are always errors.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np
from lxml import etree

from multifinger.exceptions import ModelError, URDFInertialError

#: Relative tolerance of the triangle inequality on a URDF's principal moments
#: (URDF files print inertias with few digits, so rounding must pass).
TRIANGLE_TOLERANCE = 1e-6

_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def _number(text: str | None) -> float | None:
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        return None


def check_urdf_inertials(
    path: str | Path, *, implausible_inertia: Literal["warn", "error"] = "error"
) -> list[str]:
    """Check every link's ``<inertial>`` of a URDF file.

    Args:
        path: The URDF file.
        implausible_inertia: ``"error"`` raises for an inertia that is not
            positive definite or breaks the triangle inequality; ``"warn"``
            returns a warning line for it instead.

    Returns:
        One warning line per link let through by ``implausible_inertia="warn"``
        (the caller logs them).

    Raises:
        ModelError: If the file is not well-formed XML or has no ``<robot>``.
        URDFInertialError: For the first link whose mass or inertia breaks a
            rule.
    """
    source = str(path)
    try:
        root = etree.parse(source, etree.XMLParser(resolve_entities=False)).getroot()
    except (etree.XMLSyntaxError, OSError) as e:
        raise ModelError(f"{source}: not a well-formed URDF (XML) file: {e}") from None
    if root.tag != "robot":
        raise ModelError(
            f"{source}: not a URDF file: the root element is <{root.tag}>, not <robot>"
        )
    warnings: list[str] = []
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue  # massless link: explicitly allowed
        name = link.get("name", "?")
        mass_el = inertial.find("mass")
        raw = None if mass_el is None else mass_el.get("value")
        mass = _number(raw)
        if mass is None or not math.isfinite(mass):
            raise URDFInertialError(source, name, "mass", raw, "must be a finite number [kg]")
        if mass <= 0.0:
            raise URDFInertialError(
                source,
                name,
                "mass",
                raw,
                "must be > 0 [kg]; remove the link's <inertial> element for a massless link",
            )
        inertia_el = inertial.find("inertia")
        values = {
            k: _number(None if inertia_el is None else inertia_el.get(k)) for k in _INERTIA_KEYS
        }
        for key, val in values.items():
            if val is None or not math.isfinite(val):
                shown = None if inertia_el is None else inertia_el.get(key)
                raise URDFInertialError(
                    source, name, f"inertia {key}", shown, "must be a finite number [kg m^2]"
                )
        tensor = np.array(
            [
                [values["ixx"], values["ixy"], values["ixz"]],
                [values["ixy"], values["iyy"], values["iyz"]],
                [values["ixz"], values["iyz"], values["izz"]],
            ]
        )
        a, b, c = np.linalg.eigvalsh(tensor)
        moments = f"principal moments ({a:.4g}, {b:.4g}, {c:.4g}) kg m^2"
        scale = max(abs(c), 1e-300)
        if a < -TRIANGLE_TOLERANCE * scale:
            raise URDFInertialError(
                source, name, "inertia", moments, "a rigid body has no negative principal moment"
            )
        problems = []
        if a <= 0.0:
            problems.append("the tensor must be positive definite")
        if a + b < c * (1.0 - TRIANGLE_TOLERANCE):
            problems.append(
                "they break the triangle inequality I_a + I_b >= I_c that every rigid body "
                "satisfies"
            )
        if not problems:
            continue
        rule = " and ".join(problems)
        if implausible_inertia == "error":
            raise URDFInertialError(source, name, "inertia", moments, f"{rule}; fix the URDF")
        warnings.append(f"{source}: link {name!r}: inertia {moments}: {rule} (loaded anyway)")
    return warnings


#: Joint types whose ``<limit>`` carries a position range.
_LIMITED_JOINTS = ("revolute", "prismatic")


def check_urdf_joints(path: str | Path) -> None:
    """Refuse URDF joints that Pinocchio would load into a wrong model.

    * ``<mimic>``: Pinocchio's parser (as called here) makes a mimic joint an
      independent actuated joint, so the hand would have one motor too many
      and the coupling would be lost. Mimic joints are not supported: the
      file is refused with the joint's name (remove the ``<mimic>`` element
      to actuate it independently, or merge the coupled joints).
    * ``<limit lower upper>`` of a revolute or prismatic joint: both finite
      numbers with ``lower <= upper`` (a reversed range makes every angle
      "outside the limits").

    Args:
        path: The URDF file.

    Raises:
        ModelError: If the file is not well-formed, or for the first joint
            that breaks a rule (naming the joint, the attribute and the value).
    """
    source = str(path)
    try:
        root = etree.parse(source, etree.XMLParser(resolve_entities=False)).getroot()
    except (etree.XMLSyntaxError, OSError) as e:
        raise ModelError(f"{source}: not a well-formed URDF (XML) file: {e}") from None
    for joint in root.iter("joint"):
        name = joint.get("name", "?")
        mimic = joint.find("mimic")
        if mimic is not None:
            raise ModelError(
                f"{source}: joint {name!r} mimics joint {mimic.get('joint', '?')!r}: mimic "
                "joints are not supported (Pinocchio would load it as an independent "
                "actuated joint); remove its <mimic> element to actuate it on its own"
            )
        limit = joint.find("limit")
        if joint.get("type") not in _LIMITED_JOINTS or limit is None:
            continue
        bounds = {}
        for key in ("lower", "upper"):
            raw = limit.get(key)
            if raw is None:
                continue  # URDF default 0
            value = _number(raw)
            if value is None or not math.isfinite(value):
                raise ModelError(
                    f"{source}: joint {name!r}: limit {key} = {raw!r} is invalid: must be a "
                    "finite number [rad or m]"
                )
            bounds[key] = value
        lower, upper = bounds.get("lower", 0.0), bounds.get("upper", 0.0)
        if lower > upper:
            raise ModelError(
                f"{source}: joint {name!r}: limit lower = {lower:g} > upper = {upper:g} is "
                "invalid: must be lower <= upper [rad or m]; swap them"
            )
