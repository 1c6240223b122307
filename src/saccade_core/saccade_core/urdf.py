"""The one reading of a URDF text's root: :func:`robot_element` (the standard library's XML parser; pure)."""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree

__all__ = ["robot_element"]


def robot_element(urdf: str) -> ElementTree.Element:
    """The ``<robot>`` root of a URDF text; ``ValueError`` when the text is not XML or its root is another element."""
    try:
        root = ElementTree.fromstring(urdf)
    except ElementTree.ParseError as error:
        raise ValueError(f"the robot description is not valid XML: {error}") from error
    if root.tag != "robot":
        raise ValueError(f"the robot description's root element must be <robot>, got <{root.tag}>")
    return root
