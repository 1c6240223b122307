"""Each node's ENDPOINTS table (what docs/nodes.md shows) is what the running node publishes, subscribes and serves.

The simulated graph and a stereo_camera node run with their parameter files; for every node the graph's own
account (publishers, subscriptions, services by node) must hold every endpoint its table lists without a
condition, and nothing the table does not list (ROS's own parameter services, /rosout and /parameter_events
aside; an action's hidden topics and services count as the action).
"""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest
from rclpy._rclpy_pybind11 import NodeNameNonExistentError
from rosclient import client_node, spin_until
from rosproc import ros_env
from test_stereo_sources import write_folders

from saccade_bringup.graph import Graph, NodeSpec, config_dir, simulated_graph

pytestmark = [pytest.mark.ros, pytest.mark.slow]

BUILT_IN_TOPICS = {"/rosout", "/parameter_events"}
PARAMETER_SERVICES = (
    "describe_parameters",
    "get_parameters",
    "get_parameter_types",
    "list_parameters",
    "set_parameters",
    "set_parameters_atomically",
    "get_type_description",
)


def _observed(node, name: str) -> set[tuple[str, str, str]]:  # type: ignore[no-untyped-def]
    """(kind, name, type) of what the graph says node ``/name`` has; action parts folded into the action."""
    found: set[tuple[str, str, str]] = set()
    for kind, query in (
        ("publishes", node.get_publisher_names_and_types_by_node),
        ("subscribes", node.get_subscriber_names_and_types_by_node),
        ("service", node.get_service_names_and_types_by_node),
    ):
        for topic, types in query(name, "/"):
            if topic in BUILT_IN_TOPICS or (kind == "service" and topic.rsplit("/", 1)[-1] in PARAMETER_SERVICES):
                continue
            if "/_action/" in topic:
                action, _, part = topic.partition("/_action/")
                if part == "send_goal":
                    found.add(("action", action, types[0].rsplit("_", 1)[0]))
                continue
            found |= {(kind, topic, t) for t in types}
    return found


def test_the_tables_are_what_the_running_nodes_have(tmp_path: Path, ros_domain_id: int) -> None:
    left, right = write_folders(tmp_path, 2)
    camera = NodeSpec(
        "stereo_camera",
        "saccade_stereo_camera.stereo_camera_node",
        config_dir() / "stereo_camera.yaml",
        {"source": "image_folders", "left": str(left), "right": str(right), "loop": True},
        {
            "stereo/left/image_raw": "camera/left/image_raw",
            "stereo/right/image_raw": "camera/right/image_raw",
            "stereo/left/image_raw/compressed": "camera/left/image_raw/compressed",
            "stereo/right/image_raw/compressed": "camera/right/image_raw/compressed",
            "stereo/left/camera_info": "camera/left/camera_info",
            "stereo/right/camera_info": "camera/right/camera_info",
            "stereo/trigger": "camera/trigger",
        },
        namespace="",
    )  # apart from the sim's stereo topics
    specs = [*simulated_graph(tmp_path), camera]
    with Graph(specs, env=ros_env(ros_domain_id), log_dir=tmp_path / "logs") as graph, client_node("endpoints_test", ros_domain_id) as (node, executor):
        for spec in specs:
            _check_node(node, executor, spec, graph)


def _check_node(node, executor, spec: NodeSpec, graph: Graph) -> None:  # type: ignore[no-untyped-def]
    module = importlib.import_module(str(spec.module))
    rename = {f"/{a}": f"/{b}" for a, b in spec.remaps.items()}

    def absolute(name: str) -> str:
        full = name if name.startswith("/") else f"/{name}"
        return rename.get(full, full)

    listed = {(e.kind, absolute(e.name), e.type) for e in module.ENDPOINTS}
    required = {(e.kind, absolute(e.name), e.type) for e in module.ENDPOINTS if not e.when}
    seen: set[tuple[str, str, str]] = set()

    def complete() -> bool:
        seen.clear()
        try:
            seen.update(_observed(node, spec.name))
        except NodeNameNonExistentError:  # not discovered yet
            return False
        return required <= seen

    assert spin_until(executor, complete, 60.0), (spec.name, sorted(required - seen), graph.failed())
    assert seen <= listed, (spec.name, sorted(seen - listed))
