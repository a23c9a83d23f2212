"""URDF text that every machine writes byte for byte, and a semantic comparison of two URDFs.

Floating-point results differ in the last bit between processors (an rpy angle
written with ``repr`` is ``-1.047197551196598`` on AMD EPYC and
``-1.0471975511965979`` on Intel Sapphire Rapids). :func:`canonical_text`
therefore writes every number of a URDF's numeric attributes with
:data:`SIGNIFICANT_DIGITS` significant digits, without a negative zero: two
values one ulp apart print the same unless they straddle a rounding boundary
of the twelfth digit (a chance of about 1e-4 per value), and 12 digits keep
lengths to a picometre on a metre and angles to 1e-12 rad. Positions and
angles below :data:`ZERO_BELOW` (the residue of a rotation's rounding, whose
size differs between machines) are written as 0.

:func:`urdf_differences` compares two URDF texts as documents: the same
elements, names and non-numeric attributes, and numbers equal within a
relative tolerance. Tests compare committed robot files with fresh ones that
way, so that they do not depend on a machine's last bit.
"""

from __future__ import annotations

import math

from lxml import etree

#: Significant digits of every number written into a generated URDF.
SIGNIFICANT_DIGITS = 12

#: Attributes whose value is a number or a space-separated list of numbers.
NUMERIC_ATTRIBUTES = frozenset(
    {
        "xyz",
        "rpy",
        "value",
        "ixx",
        "ixy",
        "ixz",
        "iyy",
        "iyz",
        "izz",
        "lower",
        "upper",
        "effort",
        "velocity",
        "radius",
        "length",
        "size",
        "scale",
        "damping",
        "friction",
        "multiplier",
        "offset",
        "rising",
        "falling",
        "soft_lower_limit",
        "soft_upper_limit",
        "k_position",
        "k_velocity",
        "rgba",
    }
)


def format_number(x: float, digits: int = SIGNIFICANT_DIGITS) -> str:
    """``x`` with ``digits`` significant digits, shortest form, never ``-0``.

    Args:
        x: A finite number.
        digits: Significant digits (>= 1).
    """
    text = f"{float(x):.{digits}g}"
    if float(text) == 0.0:
        return "0"
    return text


#: Positions [m] and angles [rad] smaller than this are written as 0 (rounding residue).
ZERO_BELOW = 1e-12

#: Attributes holding positions or angles (snapped to 0 below :data:`ZERO_BELOW`).
_POSE_ATTRIBUTES = frozenset({"xyz", "rpy"})


def _canonical_value(name: str, text: str) -> str:
    parts = text.split()
    try:
        values = [float(p) for p in parts]
    except ValueError:  # not numeric after all: leave it as written
        return text
    if not all(math.isfinite(x) for x in values):
        return text
    if name in _POSE_ATTRIBUTES:
        values = [0.0 if abs(x) < ZERO_BELOW else x for x in values]
    return " ".join(format_number(x) for x in values)


def canonicalize(tree: etree._ElementTree | etree._Element) -> None:
    """Rewrite, in place, every numeric attribute of ``tree`` in canonical form."""
    root = tree.getroot() if isinstance(tree, etree._ElementTree) else tree
    for element in root.iter():
        if not isinstance(element.tag, str):  # comments, processing instructions
            continue
        for name, value in element.attrib.items():
            if name in NUMERIC_ATTRIBUTES:
                element.set(name, _canonical_value(name, value))


def canonical_text(tree: etree._ElementTree) -> str:
    """The URDF document ``tree`` as text, numbers canonical (same bytes on every machine)."""
    canonicalize(tree)
    text = etree.tostring(tree, xml_declaration=True, pretty_print=True, encoding="utf-8")
    return text.decode("utf-8")


def _numbers(text: str) -> list[float] | None:
    try:
        return [float(p) for p in text.split()]
    except ValueError:
        return None


def urdf_differences(a: str, b: str, *, rtol: float = 1e-9, atol: float = 1e-12) -> list[str]:
    """Where two URDF texts differ as documents (empty: the same robot).

    Elements are compared in order, with their tags, their text and their
    attributes; numeric attributes (:data:`NUMERIC_ATTRIBUTES`) element-wise
    within ``atol + rtol * |b|``. Comments and whitespace are ignored.

    Args:
        a: One URDF text.
        b: The other (the reference of the tolerance).
        rtol: Relative tolerance of numbers.
        atol: Absolute tolerance of numbers.

    Returns:
        One line per difference (at most 20), naming the element path.
    """
    parser = etree.XMLParser(remove_comments=True, remove_blank_text=True)
    ra = etree.fromstring(a.encode("utf-8"), parser)
    rb = etree.fromstring(b.encode("utf-8"), parser)
    out: list[str] = []

    def where(e: etree._Element) -> str:
        name = e.get("name")
        return f"{e.getroottree().getpath(e)}" + (f" ({name})" if name else "")

    def walk(x: etree._Element, y: etree._Element) -> None:
        if len(out) >= 20:
            return
        if x.tag != y.tag:
            out.append(f"{where(y)}: element <{x.tag}> instead of <{y.tag}>")
            return
        if (x.text or "").strip() != (y.text or "").strip():
            out.append(f"{where(y)}: text {x.text!r} instead of {y.text!r}")
        if set(x.attrib) != set(y.attrib):
            out.append(f"{where(y)}: attributes {sorted(x.attrib)} instead of {sorted(y.attrib)}")
        for name in sorted(set(x.attrib) & set(y.attrib)):
            u, w = x.get(name), y.get(name)
            nu, nw = _numbers(u), _numbers(w)
            if name in NUMERIC_ATTRIBUTES and nu is not None and nw is not None:
                same = len(nu) == len(nw) and all(
                    abs(p - r) <= atol + rtol * abs(r) for p, r in zip(nu, nw)
                )
            else:
                same = u == w
            if not same:
                out.append(f"{where(y)}: {name}={u!r} instead of {w!r}")
        cx, cy = list(x), list(y)
        if len(cx) != len(cy):
            out.append(f"{where(y)}: {len(cx)} child elements instead of {len(cy)}")
        for p, r in zip(cx, cy):
            walk(p, r)

    walk(ra, rb)
    return out[:20]
