"""scalf_tools.dds_env: the DDS environment the harness and the scenario runner give a graph."""

from __future__ import annotations

from pathlib import Path

import pytest

from scalf_tools.dds_env import localhost_dds_env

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
