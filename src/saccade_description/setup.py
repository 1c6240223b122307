"""ament_python set-up of saccade_description (installs urdf/, rviz/ and foxglove/ with it)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "saccade_description"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/urdf", glob("urdf/*.xacro")),
        (f"share/{PACKAGE}/rviz", glob("rviz/*.rviz")),
        (f"share/{PACKAGE}/foxglove", glob("foxglove/*.json")),
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},  # colcon test runs pytest (setup.cfg names the tests)
    zip_safe=True,
    maintainer="saccade developers",
    maintainer_email="saccade-dev@example.org",
    description="The stereo pan-tilt head's robot model (URDF/xacro from a rig file), its TF, and the learned camera frames.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "state_publisher = saccade_description.state_publisher_node:main",
            "urdf = saccade_description.urdf:main",
        ]
    },
)
