"""ament_python set-up of scalf_description."""
from glob import glob

from setuptools import find_packages, setup

package_name = "scalf_description"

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
    description="SCalf-III robot parameters, loader, leg kinematics, URDF and the state "
                "publisher.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            f"state_publisher = {package_name}.state_publisher_node:main",
        ],
    },
)
