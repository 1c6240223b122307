"""Where a simulated head's PTU pty is linked from by default: one path per ROS namespace.

The ``sim`` node makes a symlink to its emulated PTU's pseudo-terminal and ``ptu_driver`` opens it.
Left at ``auto`` (:data:`AUTO`), both resolve the path from their own namespace with
:func:`namespaced_pty_link`, so a sim and a driver in ``/head1`` meet on one link while a second
head in ``/head2`` gets another: ``<tmp>/saccade_ptu`` in the root namespace,
``<tmp>/saccade_ptu-head1`` in ``/head1``, ``<tmp>/saccade_ptu-robot-head1`` in ``/robot/head1``
(``-`` cannot occur in a ROS name, so two namespaces never share a link). ``<tmp>`` is
:func:`tempfile.gettempdir` (``$TMPDIR``, else ``/tmp``). Pure: no ROS.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

__all__ = ["AUTO", "namespaced_pty_link", "resolve_pty_link"]

AUTO = "auto"
"""The value of ``sim``'s ``pty_link`` and ``ptu_driver``'s ``port`` that stands for :func:`namespaced_pty_link`."""

_NAMESPACE = re.compile(r"^/?$|^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*/?$")


def namespaced_pty_link(namespace: str) -> Path:
    """The default PTU link of a head in ROS namespace ``namespace`` (``"/"``, ``""``, ``"/head1"``, ``"robot/head1"``).

    ``ValueError`` quoting the namespace when it is not a ROS namespace.
    """
    if not isinstance(namespace, str) or not _NAMESPACE.match(namespace):
        raise ValueError(f"not a ROS namespace: {namespace!r} (expected e.g. '/', '/head1' or '/robot/head1')")
    parts = [part for part in namespace.split("/") if part]
    return Path(tempfile.gettempdir()) / "-".join(["saccade_ptu", *parts])


def resolve_pty_link(value: str, namespace: str) -> str:
    """``value`` itself, or for :data:`AUTO` the namespace's link (:func:`namespaced_pty_link`)."""
    return str(namespaced_pty_link(namespace)) if value == AUTO else value
