"""ament_python set-up of scalf_estimator."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "scalf_estimator"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="SCalf developers",
    maintainer_email="dev@scalf.invalid",
    description="Torso state estimator (IMU + leg kinematics Kalman filter) for SCalf-III.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            f"estimator = {PACKAGE}.estimator_node:main",
        ],
    },
)
