"""Keyboard teleop logic without rclpy: keys -> velocity command and gait requests.

`KeyDecoder` turns the bytes a terminal sends into key names (arrow keys arrive as escape
sequences); `TeleopCore.handle(key)` updates the command and says what to publish;
`status_line` renders the command and the gait state for the terminal. The node
(`teleop_keyboard_node`) only reads the terminal and publishes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

# GaitRequest / GaitState constants (scalf_msgs), repeated so the core needs no ROS import.
STAND, TROT, FLYING_TROT, AUTO = 0, 1, 2, 3
GAIT_NAMES = {STAND: "stand", TROT: "trot", FLYING_TROT: "flying trot", AUTO: "auto"}

# key -> (axis, direction); axis 0 = vx, 1 = vy, 2 = wz (REP-103: +y left, +wz turns left)
MOVE_KEYS: dict[str, tuple[int, int]] = {
    "w": (0, +1), "up": (0, +1),
    "s": (0, -1), "down": (0, -1),
    "a": (1, +1),
    "d": (1, -1),
    "q": (2, +1), "left": (2, +1),
    "e": (2, -1), "right": (2, -1),
}
STOP_KEYS = frozenset({" ", "k"})
GAIT_KEYS = {"0": STAND, "1": TROT, "2": FLYING_TROT, "3": AUTO}
HELP_KEYS = frozenset({"h", "?"})
ESTOP_KEY, ESTOP_RELEASE_KEY = "x", "X"   # the sim's /estop service: engage / release
RESET_FALL_KEY = "r"                      # the gait FSM's /gait_fsm/reset_fall service
QUIT_KEYS = frozenset({"\x03", "\x04"})  # Ctrl-C (when the terminal sends it), Ctrl-D

HELP = """\
SCalf keyboard teleop: publishes /cmd_vel (base_link) and /gait_request
  w / s  or  up / down     vx   +/- one step   (forward / back)
  a / d                    vy   +/- one step   (left / right)
  q / e  or  left / right  yaw  +/- one step   (turn left / right)
  space or k               stop (all zero)
  0 stand   1 trot   2 flying trot   3 auto    (gait requests; the gait FSM decides)
  x                        E-STOP: valves closed, joints damped (also zeroes the command)
  X (shift-x)              release the e-stop
  r                        reset a detected fall (the robot stands up, then stands)
  h or ?                   this help
  Ctrl-C or Ctrl-D         quit (sends a zero command first)"""

_ESCAPES = {"\x1b[A": "up", "\x1b[B": "down", "\x1b[C": "right", "\x1b[D": "left",
            "\x1bOA": "up", "\x1bOB": "down", "\x1bOC": "right", "\x1bOD": "left"}


class KeyDecoder:
    """Bytes from a terminal -> key names; arrow-key escape sequences become up/down/..."""

    def __init__(self) -> None:
        self._pending = ""

    def feed(self, data: str) -> list[str]:
        """Decode `data` (may hold several keys or part of an escape sequence)."""
        out: list[str] = []
        buf = self._pending + data
        self._pending = ""
        i = 0
        while i < len(buf):
            ch = buf[i]
            if ch != "\x1b":
                out.append(ch)
                i += 1
                continue
            seq = buf[i:i + 3]
            if seq in _ESCAPES:
                out.append(_ESCAPES[seq])
                i += 3
            elif len(seq) < 3 and any(e.startswith(seq) for e in _ESCAPES):
                self._pending = seq  # an incomplete sequence: wait for the rest
                break
            else:
                out.append("esc")
                i += 1
        return out

    def flush(self) -> list[str]:
        """Keys held back as a possible escape sequence (call when input pauses)."""
        pending, self._pending = self._pending, ""
        return ["esc"] + list(pending[1:]) if pending else []


@dataclass(frozen=True)
class TeleopConfig:
    """Step sizes and limits of the command [m/s, m/s, rad/s]."""

    vx_step: float = 0.1
    vy_step: float = 0.05
    wz_step: float = 0.1
    vx_max: float = 4.0
    vx_min: float = -0.8
    vy_max: float = 0.3
    wz_max: float = 0.5

    def __post_init__(self) -> None:
        for name in ("vx_step", "vy_step", "wz_step", "vx_max", "vy_max", "wz_max"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not self.vx_min <= 0.0:
            raise ValueError(f"vx_min must be <= 0, got {self.vx_min}")


@dataclass
class Action:
    """What one key asks the node to do."""

    publish_cmd: bool = False
    gait: int | None = None
    quit: bool = False
    show_help: bool = False
    estop: bool | None = None   # True: engage the e-stop, False: release it
    reset_fall: bool = False
    message: str = ""


@dataclass
class TeleopCore:
    """The operator's command: (vx, vy, wz) in base_link and the last gait request."""

    config: TeleopConfig = field(default_factory=TeleopConfig)
    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0
    requested: int | None = None

    @property
    def command(self) -> tuple[float, float, float]:
        """(vx, vy, wz) as published."""
        return (self.vx, self.vy, self.wz)

    def _limits(self, axis: int) -> tuple[float, float]:
        c = self.config
        return ((c.vx_min, c.vx_max), (-c.vy_max, c.vy_max), (-c.wz_max, c.wz_max))[axis]

    def _step(self, axis: int) -> float:
        c = self.config
        return (c.vx_step, c.vy_step, c.wz_step)[axis]

    def handle(self, key: str) -> Action:
        """Apply one key (a character or a name from `KeyDecoder`)."""
        if key in MOVE_KEYS:
            axis, sign = MOVE_KEYS[key]
            values = [self.vx, self.vy, self.wz]
            lo, hi = self._limits(axis)
            # Round to the step grid so repeated steps land on 0.0 exactly.
            step = self._step(axis)
            new = round((values[axis] + sign * step) / step) * step
            values[axis] = min(hi, max(lo, round(new, 9))) + 0.0  # no -0.0
            self.vx, self.vy, self.wz = values
            return Action(publish_cmd=True)
        if key in STOP_KEYS:
            self.stop()
            return Action(publish_cmd=True, message="stop")
        if key in GAIT_KEYS:
            self.requested = GAIT_KEYS[key]
            return Action(gait=self.requested,
                          message=f"requested {GAIT_NAMES[self.requested]}")
        if key == ESTOP_KEY:
            self.stop()
            return Action(publish_cmd=True, estop=True, message="E-STOP requested")
        if key == ESTOP_RELEASE_KEY:
            return Action(estop=False, message="e-stop release requested")
        if key == RESET_FALL_KEY:
            return Action(reset_fall=True, message="fall reset requested")
        if key in HELP_KEYS:
            return Action(show_help=True)
        if key in QUIT_KEYS:
            self.stop()
            return Action(publish_cmd=True, quit=True)
        return Action()

    def stop(self) -> None:
        """Zero the command."""
        self.vx = self.vy = self.wz = 0.0


@dataclass(frozen=True)
class GaitView:
    """What the status line shows of /gait_state."""

    gait: int
    requested: int
    cmd_vel: tuple[float, float, float]
    transition: bool
    reason: str
    t: float


def status_line(core: TeleopCore, view: GaitView | None, connected: bool) -> str:
    """One terminal line: the command, the request and the gait FSM's state."""
    vx, vy, wz = core.command
    asked = GAIT_NAMES.get(core.requested, "-") if core.requested is not None else "-"
    line = f"cmd vx {vx:+.2f} vy {vy:+.2f} wz {wz:+.2f} | asked {asked:<11} | "
    if view is None:
        line += "gait_state: none yet" + ("" if connected else " (no gait_fsm)")
        return line
    lx, ly, lz = view.cmd_vel
    line += (f"gait {GAIT_NAMES.get(view.gait, str(view.gait))}"
             f"{' (switching)' if view.transition else ''}"
             f" limited {lx:+.2f} {ly:+.2f} {lz:+.2f} t={view.t:.1f}s")
    if view.reason:
        line += f" | {view.reason}"
    return line
