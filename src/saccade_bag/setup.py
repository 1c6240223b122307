"""ament_python set-up of saccade_bag."""

from setuptools import find_packages, setup

PACKAGE = "saccade_bag"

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
    description="rosbag2-compatible MCAP recording and replay, and offline learning from recorded exploration bags.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            f"record = {PACKAGE}.record_node:main",
            f"play = {PACKAGE}.play_node:main",
        ]
    },
)
