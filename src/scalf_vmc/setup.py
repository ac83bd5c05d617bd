"""ament_python set-up of scalf_vmc."""
from glob import glob

from setuptools import find_packages, setup

package_name = "scalf_vmc"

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
    description="SCalf-III stance/swing virtual model control with a ProxSuite force QP.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["vmc = scalf_vmc.vmc_node:main"]},
)
