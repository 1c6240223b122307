"""ament_python set-up of saccade_sim."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "saccade_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},  # colcon test runs pytest (setup.cfg names the tests)
    zip_safe=True,
    maintainer="saccade developers",
    maintainer_email="saccade-dev@example.org",
    description="Physically honest simulated stereo pan-tilt head: rig and scene models, renderer, PTU-D46 emulator on a pseudo-terminal.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "sim = saccade_sim.sim_node:main",
            "ptu_emulator = saccade_sim.ptu_emulator:main",
        ]
    },
)
