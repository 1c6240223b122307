"""ament_python set-up of saccade_bringup: its launch files and its config/ (node parameters, rigs, scenes, cameras)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "saccade_bringup"
CONFIG = "config"  # node parameters, rigs, scenes, camera calibrations (the repository's config/ links here)

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
        (f"share/{PACKAGE}/config", glob(f"{CONFIG}/*.yaml")),
        (f"share/{PACKAGE}/config/rigs", glob(f"{CONFIG}/rigs/*.yaml")),
        (f"share/{PACKAGE}/config/scenes", glob(f"{CONFIG}/scenes/*.yaml")),
        (f"share/{PACKAGE}/config/worlds", glob(f"{CONFIG}/worlds/*.yaml")),
        (f"share/{PACKAGE}/config/camera_info", glob(f"{CONFIG}/camera_info/*.yaml")),
        (f"share/{PACKAGE}/config/fastdds", glob(f"{CONFIG}/fastdds/*.xml")),
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},  # colcon test runs pytest (setup.cfg names the tests)
    zip_safe=True,
    maintainer="saccade developers",
    maintainer_email="saccade-dev@example.org",
    description="Bring-up of the saccade graph: launch file, process bring-up, end-to-end demo.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["bringup = saccade_bringup.bringup:main", "demo = saccade_bringup.demo:main"]},
)
