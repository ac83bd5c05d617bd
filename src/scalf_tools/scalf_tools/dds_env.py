"""The DDS environment of a graph's processes: this host only, and no shared memory; or, for
a graph on more than one host, the subnet.

scripts/env.sh gives a shell the same default (and the subnet one when the shell asks for
ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET); this module is for the programs that start nodes
themselves (the scenario runner, the integration-test harness), so that their graphs get it
whatever the calling shell set. The reason, and what the profiles contain, is in
scripts/fastdds_localhost.xml and scripts/fastdds_subnet.xml.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

RANGE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
PROFILE = "FASTRTPS_DEFAULT_PROFILES_FILE"
FASTRTPS = "rmw_fastrtps_cpp"


def profile_path(env: Mapping[str, str], name: str = "localhost") -> Path:
    """scripts/fastdds_<name>.xml of this checkout (SCALF_ROOT, set by scripts/env.sh)."""
    root = env.get("SCALF_ROOT")
    if not root:
        raise RuntimeError("SCALF_ROOT is not set: source scripts/env.sh first")
    path = Path(root) / "scripts" / f"fastdds_{name}.xml"
    if not path.is_file():
        raise RuntimeError(f"the Fast DDS profile {path} is missing")
    return path


def localhost_dds_env(env: Mapping[str, str]) -> dict[str, str]:
    """`env` with discovery and data kept on 127.0.0.1.

    With Fast DDS (the Jazzy default rmw): range SYSTEM_DEFAULT and our profile, UDPv4 on
    127.0.0.1 without shared memory. With another rmw: range LOCALHOST.
    """
    out = dict(env)
    if out.get("RMW_IMPLEMENTATION", FASTRTPS) == FASTRTPS:
        out[RANGE] = "SYSTEM_DEFAULT"
        out[PROFILE] = str(profile_path(out))
    else:
        out[RANGE] = "LOCALHOST"
    return out


def subnet_dds_env(env: Mapping[str, str]) -> dict[str, str]:
    """`env` with discovery on the subnet (the standard ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET;
    ROS_STATIC_PEERS, if set, adds unicast peers), as scripts/env.sh gives a shell that asks
    for it. With Fast DDS: our profile, UDPv4 on every interface without shared memory."""
    out = dict(env)
    out[RANGE] = "SUBNET"
    if out.get("RMW_IMPLEMENTATION", FASTRTPS) == FASTRTPS:
        out[PROFILE] = str(profile_path(out, "subnet"))
    else:
        out.pop(PROFILE, None)
    return out


if __name__ == "__main__":  # pragma: no cover - a check by hand
    print({k: v for k, v in localhost_dds_env(os.environ).items() if k in (RANGE, PROFILE)})
