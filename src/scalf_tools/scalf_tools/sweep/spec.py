"""Sweep files: a base scenario, axes over its values, and the points they span (no rclpy).

A sweep file (docs/robustness_maps.md, "Sweep files"):

    name: push_trot
    scenario: ../scenarios/push_trot.yaml     # relative to the sweep file
    points: grid                              # or {random: N, seed: S}
    survival: no_fall                         # the check a map shows (default: all checks)
    preconditions: [min_impact_dv]            # checks that say the point tested what it
                                              # should (the stimulus); others are invalid
    axes:
      - {name: force, set: events.push.force, values: [1000, 2000, 3000], unit: N}
      - {name: direction_deg, set: events.push.direction_deg, range: {from: 0, to: 315, num: 8}}
    maps: [{x: direction_deg, y: force}]

`set` targets: `world_params.KEY`, `params.NODE.NAME`, `seed` (the sim's seed), and
`events.LABEL.FIELD` where LABEL is an event's label (else its action) and FIELD is `t`; for
a push also `force` (horizontal magnitude [N]), `direction_deg` (world frame, 0 = +x, 90 = +y)
and `phase` (fraction of a stride 1/f after the event's t, f the step frequency of the gait
requested last before it); for a cmd_vel `vx`, `vy`, `wz`. Every error is a `SweepError`
naming the file and the key.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

TOP_KEYS = ("name", "description", "scenario", "points", "axes", "maps", "survival",
            "preconditions", "profile")
EVENT_FIELDS = {"push": ("t", "force", "direction_deg", "phase"),
                "cmd_vel": ("t", "vx", "vy", "wz")}
STRIDE_PARAMS = {"trot": "trot_step_frequency", "flying_trot": "flying_trot_step_frequency"}


class SweepError(ValueError):
    """A bad sweep file: the message names the file and the key."""


@dataclass(frozen=True)
class Axis:
    """One swept quantity: its column name, where it goes, and its values (or range)."""

    name: str
    target: str                       # the `set` string
    values: tuple[Any, ...] = ()      # grid values (random: chosen from, if no range)
    lo: float | None = None           # range (random: uniform in [lo, hi])
    hi: float | None = None
    unit: str = ""                    # for the maps' labels


@dataclass(frozen=True)
class Point:
    """One point of a sweep: its index, axis values and stable id (for re-runs)."""

    index: int
    values: dict[str, Any]

    @property
    def id(self) -> str:
        """p and 12 hex digits of the axis values: the same point has the same id in a re-run."""
        text = json.dumps(self.values, sort_keys=True, default=float)
        return "p" + hashlib.sha1(text.encode()).hexdigest()[:12]


@dataclass
class Sweep:
    """A parsed, validated sweep file."""

    name: str
    source: Path
    scenario_path: Path
    scenario_doc: dict[str, Any]
    axes: list[Axis]
    mode: str = "grid"                # grid | random
    samples: int = 0
    sample_seed: int = 0
    survival: str | None = None       # a check name, None: every check (the run's verdict)
    preconditions: list[str] = field(default_factory=list)   # checks a valid point passed
    maps: list[tuple[str, str | None]] = field(default_factory=list)
    description: str = ""
    profile: str | None = None

    def points(self) -> list[Point]:
        """Every point: the grid in file order (last axis fastest), or the seeded samples."""
        if self.mode == "grid":
            combos = itertools.product(*(a.values for a in self.axes))
            return [Point(i, dict(zip((a.name for a in self.axes), c)))
                    for i, c in enumerate(combos)]
        rng = np.random.default_rng(self.sample_seed)
        out = []
        for i in range(self.samples):
            vals = {}
            for a in self.axes:
                if a.lo is not None and a.hi is not None:
                    vals[a.name] = round(float(rng.uniform(a.lo, a.hi)), 6)
                else:
                    vals[a.name] = a.values[int(rng.integers(len(a.values)))]
            out.append(Point(i, vals))
        return out


def _err(src: Path | str, key: str, text: str) -> SweepError:
    return SweepError(f"{src}: {key}: {text}" if key else f"{src}: {text}")


def _number(v: Any, src: Path, key: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise _err(src, key, f"must be a finite number, got {v!r}")
    return float(v)


def _parse_axis(i: int, raw: Any, mode: str, src: Path) -> Axis:
    key = f"axes[{i}]"
    if not isinstance(raw, dict):
        raise _err(src, key, "must be a mapping {name, set, values | range}")
    extra = set(raw) - {"name", "set", "values", "range", "unit"}
    if extra:
        raise _err(src, f"{key}.{sorted(extra)[0]}", "unknown key (name, set, values, range, "
                   "unit)")
    unit = raw.get("unit", "")
    if not isinstance(unit, str):
        raise _err(src, f"{key}.unit", f"must be a string, got {unit!r}")
    name = raw.get("name")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name):
        raise _err(src, f"{key}.name", f"must be a word (letters, digits, _), got {name!r}")
    target = raw.get("set")
    if not isinstance(target, str) or not target:
        raise _err(src, f"{key}.set", "is missing (world_params.KEY, params.NODE.NAME, seed or "
                   "events.LABEL.FIELD)")
    if ("values" in raw) == ("range" in raw):
        raise _err(src, key, "give exactly one of values (a list) and range {from, to[, num]}")
    if "values" in raw:
        vals = raw["values"]
        if not isinstance(vals, list) or not vals:
            raise _err(src, f"{key}.values", "must be a non-empty list")
        return Axis(name, target, tuple(vals), unit=unit)
    rng = raw["range"]
    if not isinstance(rng, dict) or set(rng) - {"from", "to", "num"} or \
            not {"from", "to"} <= set(rng):
        raise _err(src, f"{key}.range", "must be {from: A, to: B[, num: N]}")
    lo = _number(rng["from"], src, f"{key}.range.from")
    hi = _number(rng["to"], src, f"{key}.range.to")
    if hi < lo:
        raise _err(src, f"{key}.range.to", f"{hi:g} is below from = {lo:g}")
    if mode == "random" and "num" not in rng:
        return Axis(name, target, (), lo, hi, unit)
    num = rng.get("num")
    if isinstance(num, bool) or not isinstance(num, int) or num < 1:
        raise _err(src, f"{key}.range.num", f"must be a whole number >= 1 (a grid needs it), "
                   f"got {num!r}")
    vals = tuple(round(float(v), 9) for v in np.linspace(lo, hi, num))
    return Axis(name, target, vals, lo, hi, unit)


def _event_index(doc: dict[str, Any], label: str) -> int | None:
    events = doc.get("events") or []
    for i, e in enumerate(events):
        if isinstance(e, dict) and e.get("label") == label:
            return i
    for i, e in enumerate(events):
        if isinstance(e, dict) and label in e:
            return i
    return None


def _requested_gait(doc: dict[str, Any], before: int) -> str | None:
    gait = None
    for e in (doc.get("events") or [])[:before]:
        if isinstance(e, dict) and "gait" in e:
            gait = e["gait"]
    return gait


def stride_frequency(doc: dict[str, Any], index: int, src: str) -> float:
    """The step frequency f [Hz] of the gait requested last before event `index`: the
    scenario's gait_fsm parameter, else the installed gait_fsm.yaml default."""
    from scalf_tools.scenario.params import declared_params

    gait = _requested_gait(doc, index)
    if gait not in STRIDE_PARAMS:
        raise SweepError(f"{src}: events[{index}]: a phase needs a trot or flying_trot "
                         f"requested before the event (got {gait!r})")
    name = STRIDE_PARAMS[gait]
    value = ((doc.get("params") or {}).get("gait_fsm") or {}).get(name)
    if value is None:
        value = declared_params("gait_fsm").get(name)
    if not isinstance(value, (int, float)) or value <= 0:
        raise SweepError(f"{src}: gait_fsm {name} is not a positive number ({value!r})")
    return float(value)


def apply_point(sweep: Sweep, point: Point) -> tuple[dict[str, Any], int | None]:
    """The scenario document of a point, and the sim seed it sets (None: the scenario's).
    Raises SweepError naming the axis whose target does not exist."""
    doc = copy.deepcopy(sweep.scenario_doc)
    seed = None
    base_t: dict[int, float] = {}
    pushes: dict[int, dict[str, float]] = {}
    for i, axis in enumerate(sweep.axes):
        key = f"axes[{i}].set"
        value = point.values[axis.name]
        parts = axis.target.split(".")
        if parts == ["seed"]:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    int(value) != value:
                raise _err(sweep.source, key, f"a seed must be a whole number, got {value!r}")
            seed = int(value)
        elif parts[0] == "world_params" and len(parts) == 2:
            doc.setdefault("world_params", {})
            if not isinstance(doc["world_params"], dict):
                raise _err(sweep.source, key, "the scenario's world_params is not a mapping")
            doc["world_params"][parts[1]] = value
        elif parts[0] == "params" and len(parts) >= 3:
            doc.setdefault("params", {}).setdefault(parts[1], {})[".".join(parts[2:])] = value
        elif parts[0] == "events" and len(parts) == 3:
            j = _event_index(doc, parts[1])
            if j is None:
                raise _err(sweep.source, key, f"the scenario has no event labelled (or with the "
                           f"action) {parts[1]!r}")
            ev = doc["events"][j]
            action = next((a for a in EVENT_FIELDS if a in ev), None)
            fields = EVENT_FIELDS.get(action, ("t",))
            if parts[2] not in fields:
                raise _err(sweep.source, key, f"{parts[2]!r} is not a field of this event "
                           f"({', '.join(fields)})")
            if parts[2] == "t":
                ev["t"] = value
            elif action == "cmd_vel":
                ev["cmd_vel"][parts[2]] = value
            elif parts[2] == "phase":
                base_t[j] = float(value)
            else:
                pushes.setdefault(j, {})[parts[2]] = float(value)
        else:
            raise _err(sweep.source, key, f"unknown target {axis.target!r} (world_params.KEY, "
                       "params.NODE.NAME, seed or events.LABEL.FIELD)")
    for j, polar in pushes.items():
        ev = doc["events"][j]["push"]
        fx, fy, fz = (float(c) for c in ev.get("force", [0.0, 0.0, 0.0]))
        mag = polar.get("force", math.hypot(fx, fy))
        ang = math.radians(polar["direction_deg"]) if "direction_deg" in polar \
            else math.atan2(fy, fx)
        ev["force"] = [round(mag * math.cos(ang), 6), round(mag * math.sin(ang), 6), fz]
    for j, phase in base_t.items():
        ev = doc["events"][j]
        f = stride_frequency(doc, j, str(sweep.source))
        ev["t"] = round(float(ev["t"]) + phase / f, 6)
    return doc, seed


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file; every point's scenario is parsed once, so a bad
    value fails here, naming the file and key, before anything runs."""
    import yaml

    from scalf_tools.scenario.parse import parse_scenario
    from scalf_tools.scenario.validate import ScenarioError

    src = Path(path)
    try:
        data = yaml.safe_load(src.read_text(encoding="utf-8"))
    except OSError as exc:
        raise SweepError(f"{src}: cannot read: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise SweepError(f"{src}: not valid YAML: {exc}".splitlines()[0]) from None
    if not isinstance(data, dict):
        raise _err(src, "", "must be a mapping (name, scenario, axes, ...)")
    extra = set(data) - set(TOP_KEYS)
    if extra:
        raise _err(src, sorted(extra)[0], f"unknown key (known: {', '.join(TOP_KEYS)})")
    for req in ("name", "scenario", "axes"):
        if req not in data:
            raise _err(src, req, "is missing")
    name = data["name"]
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise _err(src, "name", f"must be a word of letters, digits, _ . -, got {name!r}")
    scen = data["scenario"]
    if not isinstance(scen, str):
        raise _err(src, "scenario", "must be a path (relative to the sweep file)")
    scen_path = (src.parent / scen).resolve()
    try:
        doc = yaml.safe_load(scen_path.read_text(encoding="utf-8"))
        parse_scenario(doc, str(scen_path))
    except OSError as exc:
        raise _err(src, "scenario", f"cannot read {scen_path}: {exc.strerror or exc}") from None
    except (yaml.YAMLError, ScenarioError) as exc:
        raise _err(src, "scenario", f"{exc}".splitlines()[0]) from None
    pts = data.get("points", "grid")
    mode, samples, sample_seed = "grid", 0, 0
    if isinstance(pts, dict):
        if set(pts) - {"random", "seed"} or "random" not in pts:
            raise _err(src, "points", "must be grid or {random: N, seed: S}")
        samples, sample_seed = pts["random"], pts.get("seed", 0)
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise _err(src, "points.random", f"must be a whole number >= 1, got {samples!r}")
        if isinstance(sample_seed, bool) or not isinstance(sample_seed, int):
            raise _err(src, "points.seed", f"must be a whole number, got {sample_seed!r}")
        mode = "random"
    elif pts != "grid":
        raise _err(src, "points", f"must be grid or {{random: N, seed: S}}, got {pts!r}")
    raw_axes = data["axes"]
    if not isinstance(raw_axes, list) or not raw_axes:
        raise _err(src, "axes", "must be a non-empty list")
    axes = [_parse_axis(i, a, mode, src) for i, a in enumerate(raw_axes)]
    names = [a.name for a in axes]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup:
        raise _err(src, "axes", f"two axes are named {dup!r}")
    survival = data.get("survival")
    check_names = list((doc.get("checks") or {}))
    if survival is not None and survival not in check_names:
        raise _err(src, "survival", f"{survival!r} is not a check of {scen_path.name} "
                   f"({', '.join(check_names) or 'none'})")
    pre = data.get("preconditions") or []
    if not isinstance(pre, list):
        raise _err(src, "preconditions", "must be a list of check names")
    for i, c in enumerate(pre):
        if c not in check_names:
            raise _err(src, f"preconditions[{i}]", f"{c!r} is not a check of {scen_path.name} "
                       f"({', '.join(check_names) or 'none'})")
        if c == survival:
            raise _err(src, f"preconditions[{i}]", f"{c!r} is the survival check itself")
    maps = []
    for i, m in enumerate(data.get("maps") or []):
        if not isinstance(m, dict) or set(m) - {"x", "y"} or "x" not in m:
            raise _err(src, f"maps[{i}]", "must be {x: AXIS[, y: AXIS]}")
        for k in ("x", "y"):
            if k in m and m[k] not in names:
                raise _err(src, f"maps[{i}].{k}", f"{m[k]!r} is not an axis ({', '.join(names)})")
        maps.append((m["x"], m.get("y")))
    if not maps:
        maps = [(names[0], names[1] if len(names) > 1 else None)]
    profile = data.get("profile")
    sweep = Sweep(name=name, source=src, scenario_path=scen_path, scenario_doc=doc, axes=axes,
                  mode=mode, samples=samples, sample_seed=sample_seed, survival=survival,
                  preconditions=list(pre),
                  maps=maps, description=str(data.get("description", "")).strip(),
                  profile=profile)
    if profile is not None:
        from scalf_tools.scenario.model import PROFILES

        if profile not in PROFILES:
            raise _err(src, "profile", f"must be one of {', '.join(PROFILES)}, got {profile!r}")
    from scalf_tools.scenario.inprocess_setup import build_setup

    for p in sweep.points():
        doc_p, seed = apply_point(sweep, p)
        try:
            sc = parse_scenario(doc_p, str(scen_path))
            if p.index == 0:
                limit = build_setup(sc, seed).push_limits[0]   # what the harness can run
            for e in sc.events:
                if e.action == "push" and math.hypot(*e.value.force) > limit:
                    raise ScenarioError(f"a push of {math.hypot(*e.value.force):.0f} N exceeds "
                                        f"the sim's disturbance_max_force {limit:.0f} N")
        except ScenarioError as exc:
            raise _err(src, "axes", f"point {p.index} {p.values}: {exc}") from None
    return sweep
