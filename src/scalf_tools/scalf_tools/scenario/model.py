"""The parsed scenario and the names a scenario file may use (no rclpy)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from scalf_tools.graph import control_names, node
from scalf_tools.scenario.triggers import When

GAITS: dict[str, int] = {"stand": 0, "trot": 1, "flying_trot": 2, "auto": 3}
GAIT_NAMES: dict[int, str] = {0: "stand", 1: "trot", 2: "flying_trot"}
# world -> {scenario world_params key: sim node parameter}
WORLD_PARAMS: dict[str, dict[str, str]] = {
    "flat": {},
    "block": {},
    "slope": {"slope_deg": "slope_deg", "friction": "friction"},
    "rough": {"friction": "friction", "rough_seed": "rough_seed",
              "rough_amplitude": "rough_amplitude", "rough_length": "rough_length",
              "rough_width": "rough_width"},
    "pendulum": {"pendulum_mass": "pendulum_mass", "pendulum_height": "pendulum_height",
                 "pendulum_x": "pendulum_x"},
}
NODES = control_names()  # the nodes a scenario's `params:` may set (scalf_tools.graph)
NODE_PACKAGES: dict[str, str] = {n: node(n).package for n in NODES}  # node (= exe) -> pkg
TOP_KEYS = ("name", "description", "paper", "world", "world_params", "duration", "events",
            "checks", "params", "allow_fall", "profile")
# The sim's sensor and actuator profiles (scalf_sim.profile.PROFILES, docs/sim_profiles.md).
# The default stays `ideal` until every paper scenario passes on the realistic robot (issue
# 17; `--profile realistic` or `profile: realistic` runs it).
PROFILES = ("ideal", "realistic")
DEFAULT_PROFILE = "ideal"
ACTIONS = ("gait", "cmd_vel", "push", "release_pendulum")
WHEN_ACTIONS = ("gait", "cmd_vel", "release_pendulum")   # a push is published before the run


@dataclass(frozen=True)
class Event:
    """One operator action at sim time t, or (t None) when its pose condition is met."""

    t: float | None
    action: str                       # one of ACTIONS
    value: Any                        # gait name | (vx, vy, wz) | Push | None
    label: str = ""
    when: When | None = None          # scalf_tools.scenario.triggers: on the estimated pose
    optional: bool = False            # a `when` that never fires does not fail the run

    @property
    def at(self) -> float:
        """Its time in the file's order: t, or the condition's `after`."""
        return self.t if self.t is not None else self.when.after  # type: ignore[union-attr]

    def describe(self) -> str:
        """Short text for progress lines and reports."""
        if self.label:
            return self.label
        if self.action == "gait":
            return f"gait {self.value}"
        if self.action == "cmd_vel":
            return "cmd_vel vx={:.2f} vy={:.2f} wz={:.2f}".format(*self.value)
        if self.action == "push":
            return "push [{:.0f}, {:.0f}, {:.0f}] N".format(*self.value.force)
        return "release pendulum"


@dataclass(frozen=True)
class Push:
    """A torso push in the world frame, from its stamp for `duration` s."""

    force: tuple[float, float, float]
    torque: tuple[float, float, float] = (0.0, 0.0, 0.0)
    duration: float | None = None     # None: the sim's disturbance_duration


@dataclass(frozen=True)
class CheckSpec:
    """A check as written in the file: kind, limit, its parameters, the paper's figure."""

    name: str
    limit: Any
    params: dict[str, Any]
    paper: Any = None
    note: str = ""


@dataclass
class Scenario:
    """A parsed, validated scenario."""

    name: str
    world: str
    duration: float
    world_params: dict[str, int | float] = field(default_factory=dict)  # as the sim declares
    events: list[Event] = field(default_factory=list)
    checks: list[CheckSpec] = field(default_factory=list)
    params: dict[str, dict[str, Any]] = field(default_factory=dict)
    description: str = ""
    paper: dict[str, str] = field(default_factory=dict)
    source: str = ""
    allow_fall: bool = False          # without checks: a fall does not fail the run
    profile: str = DEFAULT_PROFILE    # the sim's sensor and actuator profile
    seed: int | None = None           # the runner's --seed for the sim (None: the file's)

    def push_duration(self) -> float | None:
        """The one duration all pushes share (the sim's disturbance_duration), or None."""
        ds = {e.value.duration for e in self.events if e.action == "push"} - {None}
        return ds.pop() if ds else None

    def sim_params(self) -> dict[str, Any]:
        """Parameters of the sim node: world, world parameters, push duration, stop time."""
        p: dict[str, Any] = {"world": self.world, "mode": "lockstep",
                             "stop_after": float(self.duration), "profile": self.profile}
        for key, value in self.world_params.items():
            p[WORLD_PARAMS[self.world][key]] = value
        d = self.push_duration()
        if d is not None:
            p["disturbance_duration"] = d
        p.update(self.params.get("sim", {}))
        if self.seed is not None:   # the runner's --seed
            p["seed"] = int(self.seed)
        return p

    def first_event(self, action: str) -> Event | None:
        """The earliest timed event of an action (of a `resolved` scenario: also the `when`
        events that fired)."""
        evs = [e for e in self.events if e.action == action and e.t is not None]
        return evs[0] if evs else None

    def conditions(self) -> list[tuple[int, When]]:
        """(index, condition) of every `when` event."""
        return [(i, e.when) for i, e in enumerate(self.events) if e.when is not None]

    def unfired(self, pending: list[int]) -> list[dict[str, Any]]:
        """The report entry of each `when` event (index) that never fired."""
        return [{"index": i, "what": self.events[i].describe(),
                 "when": self.events[i].when.describe(),  # type: ignore[union-attr]
                 "optional": self.events[i].optional} for i in pending]

    def resolved(self, fired: dict[int, float]) -> Scenario:
        """The scenario as run: each `when` event that fired at `fired[index]` [s sim] is an
        event at that time, in time order; one that never fired is left out. The checks,
        the plot and the video read this one."""
        evs = [e if e.when is None else dataclasses.replace(e, t=fired[i])
               for i, e in enumerate(self.events) if e.when is None or i in fired]
        return dataclasses.replace(self, events=sorted(evs, key=lambda e: e.t))
