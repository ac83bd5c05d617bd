"""ament_python set-up of scalf_gait_fsm."""
from glob import glob

from setuptools import find_packages, setup

package_name = "scalf_gait_fsm"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="SCalf developers",
    maintainer_email="dev@scalf.invalid",
    description="SCalf gait state machine (paper eq. 1, §2.3.3, §2.3.4).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "gait_fsm = scalf_gait_fsm.gait_fsm_node:main",
        ],
    },
)
