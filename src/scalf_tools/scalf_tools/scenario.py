"""Scenario files: parsing, validation and the pass/fail checks (no rclpy).

A scenario (`scenarios/*.yaml`, keys in docs/scenarios.md) names a world, a sim duration, timed
operator events and checks. `load_scenario` turns the YAML into a `Scenario` or raises
`ScenarioError` naming the offending key; `evaluate_checks` computes every check on a
`RunSeries` (the ground-truth series of a recorded run, `series_from_run`) and returns
`CheckResult`s with the measured value, the limit and pass/fail. The runner that starts the
graph is `scalf_tools.scenario_run`.

Node parameters (`world_params`, `params`) are checked against the type each node declares
(`declared_params`: read from the node's source and installed config file, not imported) and
kept in that type, so an integer parameter reaches the node as `name:=7`, a double as `7.0`.
"""

from __future__ import annotations

import ast
import functools
import importlib.util
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

GAITS: dict[str, int] = {"stand": 0, "trot": 1, "flying_trot": 2, "auto": 3}
GAIT_NAMES: dict[int, str] = {0: "stand", 1: "trot", 2: "flying_trot"}
# world -> {scenario world_params key: sim node parameter}
WORLD_PARAMS: dict[str, dict[str, str]] = {
    "flat": {},
    "block": {},
    "slope": {"slope_deg": "slope_deg", "friction": "friction"},
    "rough": {"friction": "friction", "rough_seed": "rough_seed"},
    "pendulum": {"pendulum_mass": "pendulum_mass", "pendulum_height": "pendulum_height",
                 "pendulum_x": "pendulum_x"},
}
NODES = ("sim", "estimator", "vmc", "gait_fsm", "planner")
NODE_PACKAGES: dict[str, str] = {n: f"scalf_{n}" for n in NODES}   # node (= executable) -> pkg
TOP_KEYS = ("name", "description", "paper", "world", "world_params", "duration", "events",
            "checks", "params", "allow_fall")
ACTIONS = ("gait", "cmd_vel", "push", "release_pendulum")
FALL_HEIGHT = 0.45      # [m] as scalf_tools.analyze
FALL_ANGLE_DEG = 45.0   # [deg]


class ScenarioError(ValueError):
    """A scenario file is invalid; the message names the file and the key."""


@dataclass(frozen=True)
class Event:
    """One operator action at sim time t."""

    t: float
    action: str                       # one of ACTIONS
    value: Any                        # gait name | (vx, vy, wz) | Push | None
    label: str = ""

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

    def push_duration(self) -> float | None:
        """The one duration all pushes share (the sim's disturbance_duration), or None."""
        ds = {e.value.duration for e in self.events if e.action == "push"} - {None}
        return ds.pop() if ds else None

    def sim_params(self) -> dict[str, Any]:
        """Parameters of the sim node: world, world parameters, push duration, stop time."""
        p: dict[str, Any] = {"world": self.world, "mode": "lockstep",
                             "stop_after": float(self.duration)}
        for key, value in self.world_params.items():
            p[WORLD_PARAMS[self.world][key]] = value
        d = self.push_duration()
        if d is not None:
            p["disturbance_duration"] = d
        p.update(self.params.get("sim", {}))
        return p

    def first_event(self, action: str) -> Event | None:
        """The earliest event of an action."""
        evs = [e for e in self.events if e.action == action]
        return evs[0] if evs else None


# ---------------------------------------------------------------------------- node params
def installed_config(pkg: str, exe: str) -> Path | None:
    """The installed `<share>/config/<exe>.yaml` of a package (what `ros2 run` nodes read)."""
    try:
        from ament_index_python.packages import get_package_share_directory

        cfg = Path(get_package_share_directory(pkg)) / "config" / f"{exe}.yaml"
    except (ImportError, LookupError, ValueError):
        return None
    return cfg if cfg.is_file() else None


def _module_file(module: str) -> Path | None:
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.origin or not spec.origin.endswith(".py"):
        return None
    return Path(spec.origin)


def _literal_p(node: ast.AST | None) -> tuple[str, Any] | None:
    """(name, default) of a `P("name", default, ...)` call with literal arguments."""
    if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
            and node.func.id == "P" and len(node.args) >= 2):
        return None
    try:
        name, default = ast.literal_eval(node.args[0]), ast.literal_eval(node.args[1])
    except (ValueError, TypeError, SyntaxError):
        return None
    return (name, default) if isinstance(name, str) else None


def _yaml_leaves(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_yaml_leaves(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


@functools.lru_cache(maxsize=None)
def _declared(node: str) -> tuple[tuple[str, Any], ...]:
    import yaml

    pkg = NODE_PACKAGES[node]
    src = _module_file(f"{pkg}.{node}_node")
    if src is None:
        return ()
    # P(...) entries, directly or through a helper of ros_params (robot_params_param()).
    helpers: dict[str, tuple[str, Any]] = {}
    lib = _module_file("scalf_description.ros_params")
    for fn in ast.parse(lib.read_text(encoding="utf-8")).body if lib else []:
        if isinstance(fn, ast.FunctionDef):
            for st in ast.walk(fn):
                if isinstance(st, ast.Return) and (p := _literal_p(st.value)) is not None:
                    helpers[fn.name] = p
    out: dict[str, Any] = {}
    for n in ast.walk(ast.parse(src.read_text(encoding="utf-8"))):
        if (isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and not n.args
                and n.func.id in helpers):
            name, default = helpers[n.func.id]
            out[name] = default
        elif (p := _literal_p(n)) is not None:
            out[p[0]] = p[1]
    # The config file's keys: the nodes declare every one (dataclass fields, nested VMC gains).
    cfg = installed_config(pkg, node) or src.parents[1] / "config" / f"{node}.yaml"
    try:
        doc = yaml.safe_load(cfg.read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError):
        doc = {}
    for section in doc.values():
        if isinstance(section, dict) and isinstance(section.get("ros__parameters"), dict):
            out.update(_yaml_leaves(section["ros__parameters"]))
    return tuple(out.items())


def declared_params(node: str) -> dict[str, Any]:
    """{parameter: default} of every parameter a node (NODES) declares; {} if not found.

    Read, not imported (no rclpy): the literal `P(name, default, ...)` entries of
    `<pkg>/<node>_node.py` and the leaves of its installed `config/<node>.yaml` (nested keys
    joined with '.'). The type of a default is the parameter's type.
    """
    return dict(_declared(node))


def _param_value(v: Any, node: str, name: str, src: str, key: str) -> Any:
    """`v` in the type node parameter `name` is declared with; ScenarioError if it is not."""
    declared = declared_params(node)
    if not declared:
        raise ScenarioError(f"{_where(src, key)}: cannot check it: the parameters of node "
                            f"'{node}' ({NODE_PACKAGES[node]}) are not found")
    if name not in declared:
        raise ScenarioError(f"{_where(src, key)}: node '{node}' declares no such parameter")
    if not isinstance(v, (bool, int, float, str)):
        raise ScenarioError(f"{_where(src, key)} must be a scalar, got {v!r}")
    default = declared[name]
    what = f"({node} parameter '{name}' is"
    if isinstance(default, bool):
        if not isinstance(v, bool):
            raise ScenarioError(f"{_where(src, key)} must be true or false {what} a bool), "
                                f"got {v!r}")
    elif isinstance(default, int):
        if isinstance(v, bool) or not isinstance(v, int):
            raise ScenarioError(f"{_where(src, key)} must be an integer {what} an integer), "
                                f"got {v!r}")
    elif isinstance(default, float):
        v = _num(v, src, key)
    elif isinstance(default, str):
        if not isinstance(v, str):
            raise ScenarioError(f"{_where(src, key)} must be a string {what} a string), "
                                f"got {v!r}")
    else:
        raise ScenarioError(f"{_where(src, key)}: {node} parameter '{name}' is a "
                            f"{type(default).__name__}; a scenario sets scalars only")
    return v


# ---------------------------------------------------------------------------- parsing
def _where(src: str, key: str) -> str:
    return f"{src}: '{key}'" if src else f"'{key}'"


def _num(v: Any, src: str, key: str, lo: float | None = None, hi: float | None = None,
         lo_open: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ScenarioError(f"{_where(src, key)} must be a finite number, got {v!r}")
    v = float(v)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ScenarioError(f"{_where(src, key)} must be {'>' if lo_open else '>='} {lo:g}, "
                            f"got {v:g}")
    if hi is not None and v > hi:
        raise ScenarioError(f"{_where(src, key)} must be <= {hi:g}, got {v:g}")
    return v


def _mapping(v: Any, src: str, key: str) -> dict[str, Any]:
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise ScenarioError(f"{_where(src, key)} must be a mapping, got {type(v).__name__}")
    for k in v:
        if not isinstance(k, str):
            raise ScenarioError(f"{_where(src, key)} has a non-string key {k!r}")
    return v


def _unknown(d: dict[str, Any], allowed: tuple[str, ...] | list[str], src: str,
             key: str) -> None:
    bad = [k for k in d if k not in allowed]
    if bad:
        raise ScenarioError(f"{_where(src, f'{key}.{bad[0]}' if key else bad[0])}: unknown key; "
                            f"known: {', '.join(allowed) or '(none)'}")


def _vec3(v: Any, src: str, key: str) -> tuple[float, float, float]:
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise ScenarioError(f"{_where(src, key)} must be a list of 3 numbers, got {v!r}")
    return tuple(_num(x, src, f"{key}[{i}]") for i, x in enumerate(v))  # type: ignore


def _parse_event(i: int, raw: Any, duration: float, world: str, src: str) -> Event:
    key = f"events[{i}]"
    d = _mapping(raw, src, key)
    if "t" not in d:
        raise ScenarioError(f"{_where(src, key + '.t')} is missing (sim time of the event [s])")
    t = _num(d["t"], src, key + ".t", 0.0)
    if t >= duration:
        raise ScenarioError(f"{_where(src, key + '.t')} = {t:g} is not before duration "
                            f"{duration:g}")
    _unknown(d, ("t", "label", *ACTIONS), src, key)
    acts = [a for a in ACTIONS if a in d]
    if len(acts) != 1:
        raise ScenarioError(f"{_where(src, key)} needs exactly one of {', '.join(ACTIONS)}; "
                            f"got {acts or 'none'}")
    act = acts[0]
    label = d.get("label", "")
    if not isinstance(label, str):
        raise ScenarioError(f"{_where(src, key + '.label')} must be a string")
    v = d[act]
    k = f"{key}.{act}"
    if act == "gait":
        if v not in GAITS:
            raise ScenarioError(f"{_where(src, k)} must be one of {', '.join(GAITS)}, got {v!r}")
        value: Any = v
    elif act == "cmd_vel":
        m = _mapping(v, src, k)
        _unknown(m, ("vx", "vy", "wz"), src, k)
        value = tuple(_num(m.get(a, 0.0), src, f"{k}.{a}") for a in ("vx", "vy", "wz"))
    elif act == "push":
        m = _mapping(v, src, k)
        _unknown(m, ("force", "torque", "duration"), src, k)
        if "force" not in m:
            raise ScenarioError(f"{_where(src, k + '.force')} is missing ([fx, fy, fz] N, world)")
        dur = m.get("duration")
        value = Push(force=_vec3(m["force"], src, k + ".force"),
                     torque=_vec3(m.get("torque", [0.0, 0.0, 0.0]), src, k + ".torque"),
                     duration=None if dur is None else _num(dur, src, k + ".duration", 0.001,
                                                            10.0))
    else:
        if v not in (None, True) and v != {}:
            raise ScenarioError(f"{_where(src, k)} takes no arguments: write {{}}")
        if world != "pendulum":
            raise ScenarioError(f"{_where(src, k)} needs world: pendulum (world is {world})")
        value = None
    return Event(t=t, action=act, value=value, label=label)


def parse_scenario(data: Any, src: str = "") -> Scenario:
    """Validate a scenario mapping (YAML already loaded) and return the Scenario."""
    d = _mapping(data, src, "(top level)")
    _unknown(d, TOP_KEYS, src, "")
    for req in ("name", "world", "duration"):
        if req not in d:
            raise ScenarioError(f"{_where(src, req)} is missing")
    name = d["name"]
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise ScenarioError(f"{_where(src, 'name')} must be a word of letters, digits, _ . -, "
                            f"got {name!r}")
    world = d["world"]
    if world not in WORLD_PARAMS:
        raise ScenarioError(f"{_where(src, 'world')} must be one of {', '.join(WORLD_PARAMS)}, "
                            f"got {world!r}")
    wp = _mapping(d.get("world_params"), src, "world_params")
    _unknown(wp, tuple(WORLD_PARAMS[world]), src, "world_params")
    world_params = {k: _param_value(v, "sim", WORLD_PARAMS[world][k], src, f"world_params.{k}")
                    for k, v in wp.items()}
    duration = _num(d["duration"], src, "duration", 0.0, 3600.0, lo_open=True)
    raw_events = d.get("events") or []
    if not isinstance(raw_events, list):
        raise ScenarioError(f"{_where(src, 'events')} must be a list")
    events = [_parse_event(i, e, duration, world, src) for i, e in enumerate(raw_events)]
    ts = [e.t for e in events]
    if ts != sorted(ts):
        i = next(i for i in range(1, len(ts)) if ts[i] < ts[i - 1])
        raise ScenarioError(f"{_where(src, f'events[{i}].t')}: events must be in time order")
    durs = {e.value.duration for e in events if e.action == "push"} - {None}
    if len(durs) > 1:
        raise ScenarioError(f"{_where(src, 'events')}: every push must have the same duration "
                            f"(the sim's disturbance_duration), got {sorted(durs)}")
    params = _mapping(d.get("params"), src, "params")
    _unknown(params, NODES, src, "params")
    node_params: dict[str, dict[str, Any]] = {}
    for node, p in params.items():
        pm = _mapping(p, src, f"params.{node}")
        node_params[node] = {k: _param_value(v, node, k, src, f"params.{node}.{k}")
                             for k, v in pm.items()}
    paper = _mapping(d.get("paper"), src, "paper")
    _unknown(paper, ("section", "figure", "claim"), src, "paper")
    desc = d.get("description", "")
    if not isinstance(desc, str):
        raise ScenarioError(f"{_where(src, 'description')} must be a string")
    allow_fall = d.get("allow_fall", False)
    if not isinstance(allow_fall, bool):
        raise ScenarioError(f"{_where(src, 'allow_fall')} must be true or false")
    sc = Scenario(name=name, world=world, duration=duration, world_params=world_params,
                  events=events, params=node_params, description=desc.strip(),
                  paper={k: str(v) for k, v in paper.items()}, source=src,
                  allow_fall=allow_fall)
    sc.checks = [_parse_check(k, v, sc, src) for k, v in
                 _mapping(d.get("checks"), src, "checks").items()]
    return sc


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file."""
    import yaml

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not valid YAML: {exc}".splitlines()[0]) from None
    return parse_scenario(data, str(path))


# ---------------------------------------------------------------------------- run data
@dataclass
class RunSeries:
    """Ground-truth series of one run, what the checks use (time in sim seconds)."""

    t: np.ndarray                 # (N,)
    pos: np.ndarray               # (N, 3) [m] world
    rpy: np.ndarray               # (N, 3) [rad]
    v_yaw: np.ndarray             # (N, 3) vx, vy [m/s] yaw-aligned frame, yaw rate [rad/s]
    gait_t: np.ndarray = field(default_factory=lambda: np.zeros(0))   # (M,) /gait_state
    gait: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    contacts_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    contacts_fz: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))

    def window(self, t0: float | None, t1: float | None) -> np.ndarray:
        """Boolean mask of the samples with t0 <= t <= t1 (None: open)."""
        m = np.ones(len(self.t), bool)
        if t0 is not None:
            m &= self.t >= t0 - 1e-9
        if t1 is not None:
            m &= self.t <= t1 + 1e-9
        return m

    def gait_at(self, t: float) -> str | None:
        """Gait name in force at sim time t (None before the first /gait_state)."""
        i = int(np.searchsorted(self.gait_t, t + 1e-9, side="right")) - 1
        return GAIT_NAMES.get(int(self.gait[i]), "?") if i >= 0 else None


def series_from_run(run: Any) -> RunSeries:
    """RunSeries from scalf_tools.analyze.RunData (ground truth, else /odom)."""
    p = run.gt if run.gt is not None else run.est
    if p is None:
        raise ValueError("the bag has no /ground_truth/odom and no /odom")
    s = RunSeries(t=p.t, pos=p.pos, rpy=p.rpy, v_yaw=p.velocity_yaw_frame())
    if run.gait is not None:
        s.gait_t, s.gait = run.gait.t, run.gait.value[:, 0].astype(int)
    if run.contacts_fz is not None:
        s.contacts_t, s.contacts_fz = run.contacts_t, run.contacts_fz
    return s


# ---------------------------------------------------------------------------- checks
@dataclass
class CheckResult:
    """Outcome of one check."""

    name: str
    description: str
    comparison: str               # "<=", ">=", "==", "subsequence"
    limit: Any
    value: Any                    # None: could not be measured (fails)
    unit: str
    passed: bool
    paper: Any = None
    note: str = ""
    details: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"name": self.name, "description": self.description,
                "comparison": self.comparison, "limit": self.limit, "value": self.value,
                "unit": self.unit, "passed": self.passed, "paper": self.paper,
                "note": self.note, "details": self.details}


@dataclass(frozen=True)
class CheckKind:
    """A check type: its parameters (with defaults), comparison, unit and evaluator."""

    comparison: str
    unit: str
    params: dict[str, Any]
    describe: Callable[[dict[str, Any]], str]
    fn: Callable[[RunSeries, Scenario, dict[str, Any]], tuple[Any, dict[str, Any]]]
    limit_kind: str = "number"    # number | bool | gait_list | gait


def _win(p: dict[str, Any]) -> str:
    a, b = p.get("from"), p.get("to")
    if a is None and b is None:
        return "over the whole run"
    return f"from {0.0 if a is None else a:g} s to {'the end' if b is None else f'{b:g} s'}"


def _falls(s: RunSeries, sc: Scenario, p: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    m = s.window(p["from"], p["to"])
    deg = np.degrees(s.rpy[m])
    bad = (s.pos[m, 2] < FALL_HEIGHT) | (np.abs(deg[:, 0]) > FALL_ANGLE_DEG) | \
        (np.abs(deg[:, 1]) > FALL_ANGLE_DEG)
    starts = np.flatnonzero(bad & ~np.r_[False, bad[:-1]])
    t = s.t[m]
    return int(len(starts)), {"first_fall_s": float(t[starts[0]]) if len(starts) else None,
                              "min_height_m": float(s.pos[m, 2].min()) if m.any() else None}


def _mean_vx(s: RunSeries, sc: Scenario, p: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    m = s.window(p["from"], p["to"])
    if not m.any():
        return None, {"reason": "no samples in the window"}
    v = s.v_yaw[m]
    return float(v[:, 0].mean()), {"mean_vy_mps": float(v[:, 1].mean()),
                                   "min_vx_mps": float(v[:, 0].min()),
                                   "max_vx_mps": float(v[:, 0].max()),
                                   "samples": int(m.sum())}


def flight_phases(t: np.ndarray, fz: np.ndarray, threshold: float = 1.0
                  ) -> list[tuple[float, float]]:
    """(start, duration) of the intervals with all four normal forces below threshold."""
    if len(t) == 0:
        return []
    air = np.all(np.asarray(fz) < threshold, axis=1)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    out = []
    edges = np.diff(np.r_[0, air.astype(int), 0])
    for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
        out.append((float(t[a]), float((b - a) * dt)))
    return out


def _flights(s: RunSeries, sc: Scenario, p: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    if len(s.contacts_t) == 0:
        return None, {"reason": "no /foot_contacts in the bag"}
    lo = -math.inf if p["from"] is None else p["from"]
    hi = math.inf if p["to"] is None else p["to"]
    ph = [(a, d) for a, d in flight_phases(s.contacts_t, s.contacts_fz)
          if lo <= a <= hi and d >= p["min_duration"] - 1e-9]
    durs = [d for _, d in ph]
    return len(ph), {"median_duration_s": float(np.median(durs)) if durs else None,
                     "max_duration_s": float(max(durs)) if durs else None}


def _abs_angle(i: int) -> Callable[[RunSeries, Scenario, dict[str, Any]],
                                   tuple[Any, dict[str, Any]]]:
    def fn(s: RunSeries, sc: Scenario, p: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
        m = s.window(p["from"], p["to"])
        if not m.any():
            return None, {"reason": "no samples in the window"}
        a = np.degrees(np.abs(s.rpy[m, i]))
        k = int(np.argmax(a))
        return float(a[k]), {"at_s": float(s.t[m][k])}
    return fn


def _final_x(s: RunSeries, sc: Scenario, p: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    return float(s.pos[-1, 0]), {"max_x_m": float(s.pos[:, 0].max()),
                                 "final_z_m": float(s.pos[-1, 2]), "at_s": float(s.t[-1])}


def gait_sequence(s: RunSeries, t0: float | None = None, t1: float | None = None
                  ) -> list[tuple[float, str]]:
    """(time, gait) of every gait change in the window (the first entry: the gait at t0)."""
    out: list[tuple[float, str]] = []
    for t, g in zip(s.gait_t, s.gait):
        if (t0 is not None and t < t0) or (t1 is not None and t > t1):
            continue
        name = GAIT_NAMES.get(int(g), "?")
        if not out or out[-1][1] != name:
            out.append((float(t), name))
    return out


def _is_subsequence(want: list[str], have: list[str]) -> bool:
    it = iter(have)
    return all(any(w == h for h in it) for w in want)


def _gait_seq(s: RunSeries, sc: Scenario, p: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    seq = gait_sequence(s, p["from"], p["to"])
    return [g for _, g in seq], {"changes": [{"t": t, "gait": g} for t, g in seq]}


def _gait_at(s: RunSeries, sc: Scenario, p: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    t = p["t"]
    if t is None:
        ev = sc.first_event("release_pendulum") or sc.first_event("push")
        if ev is None:
            return None, {"reason": "no t given and no release_pendulum / push event"}
        t = ev.t
    return s.gait_at(t), {"t": t}


def return_crossings(s: RunSeries, x_ref: float, t_after: float) -> list[tuple[float, float]]:
    """(time, y) where the torso crosses x = x_ref moving in +x after t_after (interpolated)."""
    x, y, t = s.pos[:, 0], s.pos[:, 1], s.t
    out = []
    for i in np.flatnonzero((x[:-1] < x_ref) & (x[1:] >= x_ref)):
        if t[i] < t_after:
            continue
        a = (x_ref - x[i]) / (x[i + 1] - x[i])
        out.append((float(t[i] + a * (t[i + 1] - t[i])), float(y[i] + a * (y[i + 1] - y[i]))))
    return out


def _return_y(s: RunSeries, sc: Scenario, p: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    ev = sc.first_event("cmd_vel")
    t_ref = p["t_ref"] if p["t_ref"] is not None else (ev.t if ev else 0.0)
    i = int(np.searchsorted(s.t, t_ref))
    i = min(i, len(s.t) - 1)
    x0, y0 = float(s.pos[i, 0]), float(s.pos[i, 1])
    cr = return_crossings(s, x0, p["after"])
    det = {"start": {"t": float(s.t[i]), "x": x0, "y": y0},
           "crossings": [{"t": t, "y_error_m": y - y0} for t, y in cr]}
    if not cr:
        return None, dict(det, reason=f"the torso never crossed x = {x0:.3f} m in +x after "
                                      f"{p['after']:g} s")
    det["y_error_signed_m"] = cr[-1][1] - y0
    return abs(cr[-1][1] - y0), det


def recovery(s: RunSeries, t_trigger: float, roll_band: float, vy_band: float,
             pre_window: float, t_end: float | None = None) -> dict[str, Any]:
    """Recovery after a disturbance at t_trigger (see docs/scenarios.md).

    Reference: mean roll and yaw-frame vy over [t_trigger - pre_window, t_trigger]. The robot
    is disturbed where |roll - ref| > roll_band [rad] or |vy - ref| > vy_band [m/s]. Impact:
    the first disturbed sample after t_trigger. Recovered: the sample after the last
    disturbed one before t_end; recovery time = recovered - impact. Returns a dict with
    impact_s, recovered_s, recovery_time_s (None if it never settles before t_end), the
    peak roll deviation [deg] and peak vy deviation [m/s].
    """
    t = s.t
    t_end = float(t[-1]) if t_end is None else t_end
    pre = (t >= t_trigger - pre_window) & (t < t_trigger)
    if not pre.any():
        return {"reason": "no samples before the trigger"}
    roll, vy = s.rpy[:, 0], s.v_yaw[:, 1]
    r0, v0 = float(roll[pre].mean()), float(vy[pre].mean())
    post = (t >= t_trigger) & (t <= t_end)
    dr, dv = np.abs(roll - r0), np.abs(vy - v0)
    bad = ((dr > roll_band) | (dv > vy_band)) & post
    res: dict[str, Any] = {"trigger_s": t_trigger, "roll_ref_deg": math.degrees(r0),
                           "vy_ref_mps": v0,
                           "peak_roll_deviation_deg": float(np.degrees(dr[post].max()))
                           if post.any() else None,
                           "peak_vy_deviation_mps": float(dv[post].max()) if post.any() else None}
    idx = np.flatnonzero(bad)
    if len(idx) == 0:
        res.update(impact_s=None, recovered_s=None, recovery_time_s=0.0,
                   reason="never left the bands")
        return res
    last = int(idx[-1])
    res["impact_s"] = float(t[idx[0]])
    if last + 1 >= len(t) or t[last + 1] > t_end or t_end - t[last] < 0.5:
        res.update(recovered_s=None, recovery_time_s=None,
                   reason=f"still outside the bands within 0.5 s of the window end "
                          f"{t_end:g} s")
        return res
    res["recovered_s"] = float(t[last + 1])
    res["recovery_time_s"] = float(t[last + 1] - t[idx[0]])
    return res


def _recovery(s: RunSeries, sc: Scenario, p: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    t0 = p["t"]
    if t0 is None:
        ev = sc.first_event("release_pendulum") or sc.first_event("push")
        if ev is None:
            return None, {"reason": "no t given and no release_pendulum / push event"}
        t0 = ev.t
    r = recovery(s, t0, math.radians(p["roll_band_deg"]), p["vy_band"], p["pre_window"],
                 p["to"])
    return r.get("recovery_time_s"), r


_WINDOW = {"from": None, "to": None}
CHECKS: dict[str, CheckKind] = {
    "no_fall": CheckKind(
        "==", "falls", dict(_WINDOW), lambda p: f"no fall (torso z < {FALL_HEIGHT} m or |roll|, "
        f"|pitch| > {FALL_ANGLE_DEG:g} deg) {_win(p)}", _falls, "bool"),
    "min_mean_vx": CheckKind(
        ">=", "m/s", dict(_WINDOW), lambda p: f"mean forward speed (yaw frame, ground truth) "
        f"{_win(p)}", _mean_vx),
    "max_mean_vx": CheckKind(
        "<=", "m/s", dict(_WINDOW), lambda p: f"mean forward speed (yaw frame, ground truth) "
        f"{_win(p)}", _mean_vx),
    "min_flight_phases": CheckKind(
        ">=", "phases", dict(_WINDOW, min_duration=0.02), lambda p: f"flight phases (all four "
        f"Fz < 1 N) of at least {1e3 * p['min_duration']:.0f} ms starting {_win(p)}",
        _flights),
    "max_flight_phases": CheckKind(
        "<=", "phases", dict(_WINDOW, min_duration=0.02), lambda p: f"flight phases (all four "
        f"Fz < 1 N) of at least {1e3 * p['min_duration']:.0f} ms starting {_win(p)}",
        _flights),
    "max_abs_roll_deg": CheckKind(
        "<=", "deg", dict(_WINDOW), lambda p: f"largest |roll| {_win(p)}", _abs_angle(0)),
    "max_abs_pitch_deg": CheckKind(
        "<=", "deg", dict(_WINDOW), lambda p: f"largest |pitch| {_win(p)}", _abs_angle(1)),
    "min_final_x": CheckKind(
        ">=", "m", {}, lambda p: "torso x at the end of the run", _final_x),
    "gait_sequence": CheckKind(
        "subsequence", "", dict(_WINDOW), lambda p: f"gaits of /gait_state in this order "
        f"{_win(p)}", _gait_seq, "gait_list"),
    "gait_at": CheckKind(
        "==", "", {"t": None}, lambda p: "gait at " + (
            f"{p['t']:g} s" if p["t"] is not None else "the first release_pendulum / push"),
        _gait_at, "gait"),
    "max_return_y_error": CheckKind(
        "<=", "m", {"after": 0.0, "t_ref": None}, lambda p: "|y - y_start| where the torso "
        f"last crosses x = x_start in +x after {p['after']:g} s (start: pose at "
        + ("the first cmd_vel event" if p["t_ref"] is None else f"{p['t_ref']:g} s") + ")",
        _return_y),
    "max_recovery_time": CheckKind(
        "<=", "s", {"t": None, "to": None, "roll_band_deg": 2.0, "vy_band": 0.1,
                    "pre_window": 2.0},
        lambda p: f"time from impact (first sample outside the bands) until roll stays within "
        f"{p['roll_band_deg']:g} deg and lateral speed within {p['vy_band']:g} m/s of their "
        f"pre-impact means", _recovery),
}


def check_kind(name: str) -> str:
    """The check type of a check key: `kind` or `kind:label` (several of one kind)."""
    return name.split(":", 1)[0]


def _parse_check(name: str, raw: Any, sc: Scenario, src: str) -> CheckSpec:
    key = f"checks.{name}"
    if check_kind(name) not in CHECKS:
        raise ScenarioError(f"{_where(src, key)}: unknown check; known: {', '.join(CHECKS)} "
                            "(optionally with a :label suffix)")
    kind = CHECKS[check_kind(name)]
    if isinstance(raw, dict):
        d = dict(raw)
        if "limit" not in d:
            raise ScenarioError(f"{_where(src, key + '.limit')} is missing")
        limit = d.pop("limit")
        paper = d.pop("paper", None)
        note = d.pop("note", "")
        _unknown(d, tuple(kind.params), src, key)
    else:
        limit, paper, note, d = raw, None, "", {}
    params = dict(kind.params)
    for k, v in d.items():
        if v is None:
            continue
        params[k] = _num(v, src, f"{key}.{k}", 0.0)
    lk = f"{key}.limit" if isinstance(raw, dict) else key
    if kind.limit_kind == "bool":
        if limit is not True:
            raise ScenarioError(f"{_where(src, lk)} must be true")
    elif kind.limit_kind == "gait_list":
        if (not isinstance(limit, list) or not limit
                or any(g not in GAIT_NAMES.values() for g in limit)):
            raise ScenarioError(f"{_where(src, lk)} must be a list of "
                                f"{', '.join(GAIT_NAMES.values())}")
    elif kind.limit_kind == "gait":
        if limit not in GAIT_NAMES.values():
            raise ScenarioError(f"{_where(src, lk)} must be one of "
                                f"{', '.join(GAIT_NAMES.values())}")
    else:
        limit = _num(limit, src, lk)
    for k in ("from", "to", "t", "after", "t_ref"):
        if params.get(k) is not None and params[k] > sc.duration:
            raise ScenarioError(f"{_where(src, f'{key}.{k}')} = {params[k]:g} is after the "
                                f"duration {sc.duration:g}")
    if not isinstance(note, str):
        raise ScenarioError(f"{_where(src, key + '.note')} must be a string")
    return CheckSpec(name=name, limit=limit, params=params, paper=paper, note=note)


def _compare(kind: CheckKind, value: Any, limit: Any) -> bool:
    if value is None:
        return False
    if kind.comparison == "<=":
        return bool(value <= limit)
    if kind.comparison == ">=":
        return bool(value >= limit)
    if kind.comparison == "subsequence":
        return _is_subsequence(list(limit), list(value))
    if kind.limit_kind == "bool":
        return value == 0
    return bool(value == limit)


def evaluate_checks(series: RunSeries, sc: Scenario) -> list[CheckResult]:
    """Every check of the scenario on one run."""
    out = []
    for spec in sc.checks:
        kind = CHECKS[check_kind(spec.name)]
        try:
            value, details = kind.fn(series, sc, spec.params)
        except Exception as exc:  # noqa: BLE001 - report, do not lose the other checks
            value, details = None, {"reason": f"failed: {type(exc).__name__}: {exc}"}
        limit = 0 if kind.limit_kind == "bool" else spec.limit
        out.append(CheckResult(
            name=spec.name, description=kind.describe(spec.params),
            comparison=kind.comparison, limit=limit, value=value, unit=kind.unit,
            passed=_compare(kind, value, spec.limit), paper=spec.paper, note=spec.note,
            details=dict(details, params=spec.params)))
    return out


def format_value(v: Any, unit: str = "") -> str:
    """Value for tables: 3 significant decimals for floats, lists joined by arrows."""
    if v is None:
        return "n/a"
    if isinstance(v, list):
        return " -> ".join(str(x) for x in v)
    if unit in ("falls", "phases") and isinstance(v, (int, float)) and float(v).is_integer():
        return str(int(v))
    if isinstance(v, str):
        return v
    if isinstance(v, float):
        txt = f"{v:.3f}" if abs(v) < 100 else f"{v:.1f}"
    else:
        txt = str(v)
    return f"{txt} {unit}".strip() if unit and unit not in ("falls", "phases") else txt


def check_table(results: list[CheckResult]) -> str:
    """Plain-text summary table of check results."""
    rows = [("check", "measured", "limit", "paper", "result")]
    for r in results:
        lim = (" -> ".join(r.limit) if isinstance(r.limit, list)
               else f"{r.comparison} {format_value(r.limit, r.unit)}")
        rows.append((r.name, format_value(r.value, r.unit), lim,
                     "" if r.paper is None else str(r.paper), "PASS" if r.passed else "FAIL"))
    w = [max(len(row[i]) for row in rows) for i in range(5)]
    return "\n".join("  ".join(c.ljust(w[i]) for i, c in enumerate(row)).rstrip()
                     for row in rows)
