"""ament_python set-up of saccade_learner."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "saccade_learner"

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
    description="Learning by looking: exploratory saccades, motion vectors collected from them, learning from bags, the learner node.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["learner = saccade_learner.learner_node:main", "learn_from_bag = saccade_learner.bag_learning:main"]},
)
