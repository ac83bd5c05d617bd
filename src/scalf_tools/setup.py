"""ament_python set-up of scalf_tools."""
from glob import glob

from setuptools import find_packages, setup

package_name = "scalf_tools"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml") + glob("config/*.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="SCalf developers",
    maintainer_email="dev@scalf.invalid",
    description="SCalf tools: message self-test, recorder, replay, analysis, teleop, "
                "Foxglove bridge.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "msg_selftest = scalf_tools.msg_selftest:main",
            "demo_operator = scalf_tools.operator.demo_operator:main",
            "record = scalf_tools.bag.record_node:main",
            "replay = scalf_tools.bag.replay_node:main",
            "analyze = scalf_tools.evaluation.analyze:main",
            "teleop_keyboard = scalf_tools.operator.teleop_keyboard_node:main",
            "bench_realtime = scalf_tools.bench_realtime:main",
            "foxglove_bridge = scalf_tools.foxglove.bridge_node:main",
        ],
    },
)
