"""The graph on two hosts (issue 18, item 6): the robot's nodes in one network namespace, a
workstation in another, joined by a veth pair on 10.231.x.0/24. With the standard
ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (scalf_tools.dds_env.subnet_dds_env, what
scripts/env.sh gives a shell that asks for it) the workstation drives the robot; with the
default (this host only) it sees nothing of it. Needs root for `ip netns` (CI runs as root).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from collections.abc import Iterator
from dataclasses import dataclass

import pytest

from graph_helpers import NODES
from harness import ROOT
from scalf_tools.dds_env import subnet_dds_env

OPERATOR = ROOT / "tests" / "two_host_operator.py"
pytestmark = pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                                reason="needs root and iproute2 for network namespaces")


@dataclass
class Host:
    netns: str
    address: str


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True, timeout=30)


@pytest.fixture
def two_hosts(domain_id: int) -> Iterator[tuple[Host, Host]]:
    """Two network namespaces (lo up in each) joined by a veth pair, with a multicast route
    (Fast DDS discovers over multicast on the subnet)."""
    tag = f"{os.getpid() % 10000}{domain_id}"
    hosts = (Host(f"scalf_robot{tag}", f"10.231.{domain_id}.1"),
             Host(f"scalf_ws{tag}", f"10.231.{domain_id}.2"))
    links = (f"scr{tag}"[:15], f"scw{tag}"[:15])
    try:
        for h in hosts:
            _ip("netns", "add", h.netns)
        _ip("link", "add", links[0], "type", "veth", "peer", "name", links[1])
        for h, link in zip(hosts, links):
            _ip("link", "set", link, "netns", h.netns)
            _ip("-n", h.netns, "addr", "add", f"{h.address}/24", "dev", link)
            _ip("-n", h.netns, "link", "set", link, "up")
            _ip("-n", h.netns, "link", "set", "lo", "up")
            _ip("-n", h.netns, "route", "add", "224.0.0.0/4", "dev", link)
        yield hosts
    finally:
        for h in hosts:   # deleting a namespace deletes its end of the veth pair, and so both
            subprocess.run(["ip", "netns", "del", h.netns], capture_output=True, timeout=30)


def _operator(graph, host: Host, mode: str, env: dict[str, str], timeout: float) -> dict:
    p = subprocess.run(["ip", "netns", "exec", host.netns, "python", str(OPERATOR), mode,
                        "--timeout", str(timeout)], env=env, capture_output=True, text=True,
                       timeout=timeout + 60, stdin=subprocess.DEVNULL)
    print(f"workstation {mode}: rc {p.returncode}, {p.stdout.strip()} {p.stderr[-2000:]}")
    assert p.stdout.strip(), f"the operator printed nothing: {p.stderr[-2000:]}"
    out = json.loads(p.stdout.strip().splitlines()[-1])
    out["rc"] = p.returncode
    return out


def test_a_workstation_drives_the_robot_over_the_subnet_and_not_by_default(
        two_hosts, graph) -> None:
    robot, ws = two_hosts
    subnet = subnet_dds_env(graph.env())
    for pkg, exe in NODES:
        graph.start(pkg, exe, params={"command_timeout": 2.0} if exe == "sim" else None,
                    netns=robot.netns, env=subnet)
    # the workstation, on the other host: trot requested, and seen, over the subnet
    drive = _operator(graph, ws, "drive", subnet, 180.0)
    assert drive["ok"] and drive["rc"] == 0, drive
    assert drive["seen"]["/odom"] > 0 and drive["gait"] == 1   # GaitState.TROT
    graph.assert_running()
    # the default environment (this host only), while the robot still trots on its host
    silent = _operator(graph, ws, "silent", graph.env(), 5.0)
    assert silent["ok"] and silent["rc"] == 0, silent
    graph.assert_running()
    # the stimulus of the silent check: the robot was publishing all along
    again = _operator(graph, ws, "drive", subnet, 60.0)
    assert again["ok"] and again["seen"]["/odom"] > 0, again
