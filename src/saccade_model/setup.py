"""ament_python set-up of saccade_model."""

from setuptools import find_packages, setup

PACKAGE = "saccade_model"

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
    description="The learned model of feature motion: SIFT motion vectors, sample sets, K-means prototypes, the head geometry, "
    "the locally weighted forward model and its training.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["salvage = saccade_model.salvage:main"]},
)
