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
