"""scalf_tools.dds_env: the DDS environment the harness and the scenario runner give a graph."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from xml.etree import ElementTree

import pytest

from scalf_tools.dds_env import localhost_dds_env, subnet_dds_env

ROOT = Path(__file__).resolve().parents[2]


def test_fast_dds_gets_the_loopback_profile_whatever_the_shell_set() -> None:
    env = localhost_dds_env({"SCALF_ROOT": str(ROOT), "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
                             "FASTRTPS_DEFAULT_PROFILES_FILE": "/elsewhere.xml", "KEEP": "1"})
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(ROOT / "scripts/fastdds_localhost.xml")
    assert env["KEEP"] == "1"


def test_the_profile_has_no_shared_memory_and_only_loopback() -> None:
    text = (ROOT / "scripts/fastdds_localhost.xml").read_text()
    body = text[text.index("<profiles"):]  # past the comment, which names SHM
    assert "SHM" not in body and "<useBuiltinTransports>false</useBuiltinTransports>" in body
    addresses = body.split("<address>")[1:]
    assert addresses and all(a.startswith("127.0.0.1</address>") for a in addresses)


def test_another_rmw_gets_the_localhost_range() -> None:
    env = localhost_dds_env({"SCALF_ROOT": str(ROOT), "RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"})
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in env


def test_without_scalf_root_it_says_what_to_do() -> None:
    with pytest.raises(RuntimeError, match="source scripts/env.sh"):
        localhost_dds_env({})


def test_the_subnet_env_has_the_subnet_profile_without_shared_memory() -> None:
    env = subnet_dds_env({"SCALF_ROOT": str(ROOT), "FASTRTPS_DEFAULT_PROFILES_FILE": "/x.xml",
                          "ROS_STATIC_PEERS": "10.0.0.2"})
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(ROOT / "scripts/fastdds_subnet.xml")
    assert env["ROS_STATIC_PEERS"] == "10.0.0.2"
    text = (ROOT / "scripts/fastdds_subnet.xml").read_text()
    body = text[text.index("<profiles"):]
    assert "SHM" not in body and "<useBuiltinTransports>false</useBuiltinTransports>" in body
    assert "<type>UDPv4</type>" in body and "interfaceWhiteList" not in body
    other = subnet_dds_env({"SCALF_ROOT": str(ROOT), "RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp",
                            "FASTRTPS_DEFAULT_PROFILES_FILE": "/x.xml"})
    assert other["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in other


def _env_sh(**env: str) -> tuple[str, str]:
    """(range, profile) after `source scripts/env.sh` in a shell with `env`."""
    base = {k: v for k, v in os.environ.items()
            if k not in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTRTPS_DEFAULT_PROFILES_FILE")}
    out = subprocess.run(
        ["bash", "-c", f"source {ROOT}/scripts/env.sh && echo \"$ROS_AUTOMATIC_DISCOVERY_RANGE "
         "${FASTRTPS_DEFAULT_PROFILES_FILE:-none}\""], env={**base, **env},
        capture_output=True, text=True, check=True).stdout.split()
    return out[0], out[1]


@pytest.mark.skipif(not (ROOT / ".venv" / "bin" / "python").exists(), reason="needs setup.sh")
def test_env_sh_follows_the_range_the_shell_asks_for() -> None:
    local = str(ROOT / "scripts/fastdds_localhost.xml")
    subnet = str(ROOT / "scripts/fastdds_subnet.xml")
    assert _env_sh() == ("SYSTEM_DEFAULT", local)
    assert _env_sh(ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET") == ("SUBNET", subnet)
    # ours from an earlier source follows the range; a profile of the user's own stays
    assert _env_sh(ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET",
                   FASTRTPS_DEFAULT_PROFILES_FILE=local) == ("SUBNET", subnet)
    assert _env_sh(FASTRTPS_DEFAULT_PROFILES_FILE=subnet) == ("SYSTEM_DEFAULT", local)
    assert _env_sh(ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET",
                   FASTRTPS_DEFAULT_PROFILES_FILE="/mine.xml") == ("SUBNET", "/mine.xml")
    assert _env_sh(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST") == ("LOCALHOST", "none")


def test_the_profile_repeats_its_first_announcements() -> None:
    """A joining participant announces itself 20 times, 100 ms apart, so that a graph does not
    wait for the 3-s periodic announcement to find it (scripts/fastdds_localhost.xml)."""
    root = ElementTree.parse(ROOT / "scripts/fastdds_localhost.xml").getroot()
    ns = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    ann = root.find("p:participant/p:rtps/p:builtin/p:discovery_config/p:initialAnnouncements",
                    ns)
    assert ann is not None
    assert int(ann.findtext("p:count", namespaces=ns)) == 20
    assert int(ann.findtext("p:period/p:nanosec", namespaces=ns)) == 100_000_000
