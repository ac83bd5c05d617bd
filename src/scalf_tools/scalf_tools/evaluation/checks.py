"""The scenario checks (docs/scenarios.md) on the ground-truth series of a run (no rclpy).

`series_from_run` turns a run's `RunData` into a `RunSeries`; `evaluate_checks` computes every
check of a scenario on it and returns `CheckResult`s with the measured value, the limit and
pass/fail. The fall, flight-phase and recovery criteria are `scalf_tools.evaluation.criteria`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from scalf_tools.evaluation.criteria import (FALL_ANGLE_DEG, FALL_HEIGHT, FLIGHT_THRESHOLD,
                                             fall_events, flight_phases, recovery)
from scalf_tools.scenario.model import GAIT_NAMES, Scenario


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
    """RunSeries from scalf_tools.evaluation.run_data.RunData (ground truth, else /odom)."""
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
    falls = fall_events(s.t[m], s.pos[m, 2], s.rpy[m])
    return len(falls), {"first_fall_s": falls[0]["t_start"] if falls else None,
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


def _abs_mean_vy(s: RunSeries, sc: Scenario, p: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    m = s.window(p["from"], p["to"])
    if not m.any():
        return None, {"reason": "no samples in the window"}
    v = s.v_yaw[m]
    return float(abs(v[:, 1].mean())), {"mean_vy_mps": float(v[:, 1].mean()),
                                        "mean_vx_mps": float(v[:, 0].mean()),
                                        "mean_yaw_rate_radps": float(v[:, 2].mean()),
                                        "samples": int(m.sum())}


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


def _trigger_time(sc: Scenario, p: dict[str, Any]) -> float | None:
    """`t`, else the first release_pendulum, else the first push event (None: none)."""
    if p["t"] is not None:
        return p["t"]
    ev = sc.first_event("release_pendulum") or sc.first_event("push")
    return None if ev is None else ev.t


def _recovery(s: RunSeries, sc: Scenario, p: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    t0 = _trigger_time(sc, p)
    if t0 is None:
        return None, {"reason": "no t given and no release_pendulum / push event"}
    r = recovery(s, t0, math.radians(p["roll_band_deg"]), p["vy_band"], p["pre_window"],
                 p["to"])
    return r.get("recovery_time_s"), r


def _impact(s: RunSeries, sc: Scenario, p: dict[str, Any], v: np.ndarray
            ) -> tuple[Any, dict[str, Any]]:
    """Largest norm of v (N, k) minus its mean over `pre_window` s before the trigger,
    within `within` s after it."""
    t0 = _trigger_time(sc, p)
    if t0 is None:
        return None, {"reason": "no t given and no release_pendulum / push event"}
    pre = s.window(t0 - p["pre_window"], t0) & (s.t < t0)
    post = s.window(t0, t0 + p["within"])
    if not pre.any() or not post.any():
        return None, {"reason": f"no samples around the trigger at {t0:g} s"}
    dv = np.linalg.norm(v[post] - v[pre].mean(axis=0), axis=1)
    i = int(np.argmax(dv))
    return float(dv[i]), {"trigger_s": t0, "at_s": float(s.t[post][i])}


def _impact_vy(s: RunSeries, sc: Scenario, p: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    return _impact(s, sc, p, s.v_yaw[:, 1:2])


def _impact_dv(s: RunSeries, sc: Scenario, p: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    return _impact(s, sc, p, s.v_yaw[:, :2])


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
    "max_abs_mean_vy": CheckKind(
        "<=", "m/s", dict(_WINDOW), lambda p: f"abs(mean lateral speed) (yaw frame, ground "
        f"truth) {_win(p)}", _abs_mean_vy),
    "min_flight_phases": CheckKind(
        ">=", "phases", dict(_WINDOW, min_duration=0.02), lambda p: f"flight phases (all four "
        f"Fz < {FLIGHT_THRESHOLD:g} N) of at least {1e3 * p['min_duration']:.0f} ms "
        f"starting {_win(p)}",
        _flights),
    "max_flight_phases": CheckKind(
        "<=", "phases", dict(_WINDOW, min_duration=0.02), lambda p: f"flight phases (all four "
        f"Fz < {FLIGHT_THRESHOLD:g} N) of at least {1e3 * p['min_duration']:.0f} ms "
        f"starting {_win(p)}",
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
    "min_impact_vy": CheckKind(
        ">=", "m/s", {"t": None, "within": 1.0, "pre_window": 2.0},
        lambda p: f"the stimulus: largest change of lateral speed from its pre-trigger mean "
        f"within {p['within']:g} s of the trigger", _impact_vy),
    "min_impact_dv": CheckKind(
        ">=", "m/s", {"t": None, "within": 1.0, "pre_window": 1.0},
        lambda p: f"the stimulus: largest change of the horizontal velocity (vector, yaw frame) "
        f"from its pre-trigger mean within {p['within']:g} s of the trigger", _impact_dv),
}


def check_kind(name: str) -> str:
    """The check type of a check key: `kind` or `kind:label` (several of one kind)."""
    return name.split(":", 1)[0]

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
