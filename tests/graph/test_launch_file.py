"""The launch file (for full ROS 2 installs; launch_ros is not on the package registry): what it names exists.

It cannot be launched here, so it is read as Python: every ``Node(package=..., executable=...)`` must
be an installed ``lib/<package>/<executable>``, every parameter file it joins must be installed with
``saccade_bringup``'s ``config/``, every override must be a parameter the node declares, and the
overrides must be those of ``simulated_graph`` for the default rig (one graph, two ways to start it).
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

from saccade_bringup.graph import simulated_graph

ROOT = Path(__file__).resolve().parents[2]
LAUNCH = ROOT / "src/saccade_bringup/launch/saccade_sim.launch.py"
INSTALL = ROOT / "install"
MODULES = {"sim": "saccade_sim.sim_node", "ptu_driver": "saccade_ptu_driver.ptu_driver_node",
           "learner": "saccade_learner.learner_node", "controller": "saccade_controller.controller_node",
           "state_publisher": "saccade_description.state_publisher_node"}  # fmt: skip


def _nodes() -> list[dict[str, object]]:
    tree = ast.parse(LAUNCH.read_text())
    dicts = {t.id: v for n in ast.walk(tree) if isinstance(n, ast.Assign) for t in n.targets
             if isinstance(t, ast.Name) and isinstance((v := n.value), ast.Dict)}  # fmt: skip
    nodes = []
    for call in (n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", None) == "Node"):
        kw = {k.arg: k.value for k in call.keywords}
        params = kw["parameters"]
        assert isinstance(params, ast.List)
        files = [a.value for c in params.elts if isinstance(c, ast.Call) for a in c.args if isinstance(a, ast.Constant)]
        keys: set[str] = set()
        for d in (e for e in params.elts if isinstance(e, ast.Dict)):
            for key, value in zip(d.keys, d.values, strict=True):
                if key is None:  # **name: the keys of that dict
                    keys |= {k.value for k in dicts[value.id].keys if isinstance(k, ast.Constant)}  # type: ignore[attr-defined]
                else:
                    keys.add(key.value)  # type: ignore[attr-defined]
        nodes.append({"package": kw["package"].value, "executable": kw["executable"].value, "files": files, "keys": keys})  # type: ignore[attr-defined]
    return nodes


def test_launch_file_names_installed_executables_files_and_declared_parameters(tmp_path: Path) -> None:
    nodes = _nodes()
    assert sorted(n["executable"] for n in nodes) == sorted(MODULES)  # type: ignore[type-var]
    assert (INSTALL / "saccade_bringup/share/saccade_bringup/launch/saccade_sim.launch.py").is_file()
    graph = {spec.name: spec for spec in simulated_graph(tmp_path)}
    for node in nodes:
        exe = INSTALL / str(node["package"]) / "lib" / str(node["package"]) / str(node["executable"])
        assert exe.is_file(), exe
        for name in node["files"]:  # type: ignore[attr-defined]
            assert (INSTALL / "saccade_bringup/share/saccade_bringup/config" / name).is_file(), name
        declared = {row[0] for row in importlib.import_module(MODULES[str(node["executable"])]).PARAMETERS}
        keys = node["keys"]
        assert keys <= declared, keys - declared  # type: ignore[operator]
        # the same overrides as the process bring-up, but for the data paths' spelling and the run's own choices
        assert set(graph[str(node["executable"])].overrides) - {"rig"} <= keys | {"joint_names"}, (node["executable"], keys)  # type: ignore[operator]
