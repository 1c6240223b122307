"""The default PTU pty link: one per ROS namespace, the same for the sim and the driver of one head."""

from __future__ import annotations

from pathlib import Path

import pytest

from saccade_core.pty_links import AUTO, namespaced_pty_link, resolve_pty_link


def test_each_namespace_has_its_own_link_and_the_root_keeps_the_plain_name(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)  # read TMPDIR again
    links = {ns: namespaced_pty_link(ns) for ns in ("/", "", "/head1", "head1/", "/head2", "/robot/head1", "/robot_head1")}
    assert links["/"] == links[""] == tmp_path / "saccade_ptu"
    assert links["/head1"] == links["head1/"] == tmp_path / "saccade_ptu-head1"
    assert links["/robot/head1"] == tmp_path / "saccade_ptu-robot-head1"
    assert len({links[n] for n in ("/", "/head1", "/head2", "/robot/head1", "/robot_head1")}) == 5  # none shared
    assert resolve_pty_link(AUTO, "/head2") == str(tmp_path / "saccade_ptu-head2")
    assert resolve_pty_link("/dev/ttyUSB0", "/head2") == "/dev/ttyUSB0"


@pytest.mark.parametrize("bad", ["head-1", "/1head", "/head 1", "//", 7])
def test_what_is_not_a_namespace_is_refused_with_the_value(bad: object) -> None:
    with pytest.raises(ValueError, match="not a ROS namespace"):
        namespaced_pty_link(bad)  # type: ignore[arg-type]
