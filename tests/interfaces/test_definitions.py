"""Our interface definitions as the upstream ``ros2 interface show --no-comments`` strips them.

ros2interface 0.32 parses each line on its own with ``rosidl_adapter`` and cuts the line where the
parsed trailing comment starts. The parser removes a unit in square brackets from the comment
(``[rad]`` becomes a ``unit`` annotation), so a line holding one is cut in the wrong place and
leaves a garbled fragment (``... pan (REP 103: positive turns lef``). Each line must strip to its
declaration (upstream keeps the ``#`` itself: it cuts one character before the comment's text, which
the parser has dedented).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from rosidl_adapter.parser import parse_message_string

ROOT = Path(__file__).resolve().parents[2] / "src" / "saccade_interfaces"
FILES = sorted([*ROOT.glob("msg/*.msg"), *ROOT.glob("srv/*.srv"), *ROOT.glob("action/*.action")])


def _no_comments(line: str) -> str | None:
    """What ``ros2 interface show --no-comments`` prints for one line (None: nothing)."""
    if line in ("---",):
        return line
    spec = parse_message_string("saccade_interfaces", "Line", line)
    if not line or spec.annotations["comment"]:
        return None
    element = spec.fields[0] if spec.fields else (spec.constants[0] if spec.constants else None)
    if element is not None and element.annotations.get("comment"):
        comment = element.annotations["comment"][0]
        start = line.find(comment)
        return line[: start - 1].strip()
    return line


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_no_comments_leaves_each_declaration_whole(path: Path) -> None:
    assert FILES, "no interface files found"
    for line in path.read_text().splitlines():
        line = line.rstrip()
        shown = _no_comments(line)
        if shown is None or shown == "---":
            continue
        declaration = line.split("#", 1)[0].strip()
        assert shown.removesuffix("#").strip() == declaration, f"{path.name}: {line!r} shows as {shown!r}"
