"""ament_python set-up of saccade_controller."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "saccade_controller"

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
    description="Saccade control from the learned forward model: minimum search, verified centring, life-long learning.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["controller = saccade_controller.controller_node:main"]},
)
