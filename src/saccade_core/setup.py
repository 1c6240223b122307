"""ament_python set-up of saccade_core."""

from setuptools import find_packages, setup

PACKAGE = "saccade_core"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},  # colcon test runs pytest (setup.cfg names the tests)
    zip_safe=True,
    maintainer="saccade developers",
    maintainer_email="saccade-dev@example.org",
    description=(
        "What every saccade package shares, without ROS: the Head seam (states, limits, stereo pairs, errors), the pixel conventions, atomic file writes."
    ),
    license="Apache-2.0",
)
