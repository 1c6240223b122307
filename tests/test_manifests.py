"""Every package's manifest declares what its installed files use: what its code and its launch files import, and
the packages whose nodes its launch files start."""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / "package.xml").is_file() and (p / p.name).is_dir())
# Python import -> its rosdep key; libraries without one must be pinned in requirements.txt instead
ROSDEP = {
    "cv2": "python3-opencv",
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "sklearn": "python3-sklearn",
    "numba": "python3-numba",
    "yaml": "python3-yaml",
    "serial": "python3-serial",
    "skimage": "python3-skimage",
    "tqdm": "python3-tqdm",
    "zstandard": "python3-zstandard",
}
PIP_ONLY = {"mcap": "mcap", "mcap_ros2": "mcap-ros2-support", "rosbags": "rosbags"}


def imports(package: str) -> set[str]:
    found: set[str] = set()
    for path in [*(SRC / package / package).rglob("*.py"), *(SRC / package / "launch").glob("*.py")]:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
    return {name for name in found if name not in sys.stdlib_module_names and name != package}


def declared(package: str) -> set[str]:
    return set(re.findall(r"<(?:exec_|build_)?depend>([^<]+)</", (SRC / package / "package.xml").read_text()))


def test_there_are_packages() -> None:
    assert len(PACKAGES) >= 8, PACKAGES


@pytest.mark.parametrize("package", PACKAGES)
def test_the_manifest_declares_every_import(package: str) -> None:
    pinned = (SRC.parent / "requirements.txt").read_text()
    missing = []
    for name in sorted(imports(package)):
        if name in PIP_ONLY:
            if not re.search(rf"^{re.escape(PIP_ONLY[name])}==", pinned, re.MULTILINE):
                missing.append(f"{name} (pin {PIP_ONLY[name]} in requirements.txt)")
        elif ROSDEP.get(name, name) not in declared(package):
            missing.append(ROSDEP.get(name, name))
    assert missing == [], f"{package}/package.xml does not declare {missing}"


def test_the_learner_and_the_simulator_do_not_declare_the_driver_or_learning_they_do_not_use() -> None:
    assert not {"saccade_ptu_driver", "saccade_stereo_camera"} & declared("saccade_learner")
    assert "saccade_learner" not in declared("saccade_sim")
    assert "saccade_stereo_camera" not in declared("saccade_controller")


def test_the_launch_files_packages_declare_launch_and_every_package_whose_nodes_they_start() -> None:
    """A launch file needs launch and launch_ros at run time (exec_depend), and each node's package."""
    from saccade_bringup.graph import DESCRIPTION, EXECUTABLES

    launching = sorted(p for p in PACKAGES if list((SRC / p / "launch").glob("*.py")))
    assert "saccade_sim" in launching and "saccade_bringup" in launching
    for package in launching:
        assert {"launch", "launch_ros"} <= declared(package), package
        for path in (SRC / package / "launch").glob("*.py"):
            started = set(re.findall(r"package=\"([a-z_]+)\"", path.read_text()))
            assert started <= declared(package) | {package}, (path.name, started - declared(package))
    # the bring-up's launch files start the rows of saccade_bringup.graph; the robot description's publisher is
    # optional (the launch goes on without it when its package is not installed)
    assert {package for package, _ in EXECUTABLES.values()} <= declared("saccade_bringup")
    assert DESCRIPTION[0] not in PACKAGES or DESCRIPTION[0] in declared("saccade_bringup")


@pytest.mark.parametrize("package", [p for p in PACKAGES if (SRC / p / "setup.py").is_file()])
def test_colcon_test_finds_a_quick_subset_of_each_python_package_s_tests(package: str) -> None:
    """colcon picks pytest for a package whose setup.py names it as a test dependency, and runs it in the package's
    folder: setup.cfg's [tool:pytest] testpaths name the repository's quick tests of that package."""
    import configparser

    assert re.search(r"extras_require=\{\"test\": \[\"pytest\"\]\}", (SRC / package / "setup.py").read_text()), package
    cfg = configparser.ConfigParser()
    cfg.read(SRC / package / "setup.cfg")
    paths = cfg["tool:pytest"]["testpaths"].split()
    assert paths, package
    for path in paths:
        test = (SRC / package / path).resolve()
        assert test.is_file() and test.name.startswith("test_"), path
        assert not re.search(r"^pytestmark = .*\bros\b", test.read_text(), re.MULTILINE), f"{path} starts node processes: not quick"


def test_the_full_ros_requirements_are_what_no_rosdep_key_provides() -> None:
    """requirements-ros.txt (for a full ROS 2 install) lists only the pip-only libraries the packages import, pinned as in
    requirements.txt: nothing that /opt/ros or a rosdep key already installs."""
    pinned = dict(re.findall(r"^([A-Za-z0-9_.-]+)==(\S+)", (SRC.parent / "requirements.txt").read_text(), re.MULTILINE))
    listed = dict(re.findall(r"^([A-Za-z0-9_.-]+)==(\S+)", (SRC.parent / "requirements-ros.txt").read_text(), re.MULTILINE))
    used = {name for package in PACKAGES for name in imports(package)}
    assert set(listed) == {PIP_ONLY[name] for name in used if name in PIP_ONLY}
    assert all(pinned.get(name) == version for name, version in listed.items()), (listed, pinned)
    assert not [name for name in listed if name.startswith("ros-")]
