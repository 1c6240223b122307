"""ament_python set-up of saccade_ros."""

from setuptools import find_packages, setup

PACKAGE = "saccade_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["py.typed", "data/*.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    extras_require={"test": ["pytest"]},  # colcon test runs pytest (setup.cfg names the tests)
    zip_safe=False,
    maintainer="saccade developers",
    maintainer_email="saccade-dev@example.org",
    description="The ROS adapters every saccade node shares: parameter tables with run-time validation, the node main with a clean stop.",
    license="Apache-2.0",
)
