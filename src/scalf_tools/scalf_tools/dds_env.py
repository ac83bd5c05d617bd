"""The DDS environment of a graph's processes: this host only, and no shared memory.

scripts/env.sh gives a shell the same default; this module is for the programs that start
nodes themselves (the scenario runner, the integration-test harness), so that their graphs get
it whatever the calling shell set. The reason, and what the profile contains, is in
scripts/fastdds_localhost.xml.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

RANGE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
PROFILE = "FASTRTPS_DEFAULT_PROFILES_FILE"
FASTRTPS = "rmw_fastrtps_cpp"


def profile_path(env: Mapping[str, str]) -> Path:
    """scripts/fastdds_localhost.xml of this checkout (SCALF_ROOT, set by scripts/env.sh)."""
    root = env.get("SCALF_ROOT")
    if not root:
        raise RuntimeError("SCALF_ROOT is not set: source scripts/env.sh first")
    path = Path(root) / "scripts" / "fastdds_localhost.xml"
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


if __name__ == "__main__":  # pragma: no cover - a check by hand
    print({k: v for k, v in localhost_dds_env(os.environ).items() if k in (RANGE, PROFILE)})
