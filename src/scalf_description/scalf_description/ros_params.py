"""Node-side helpers shared by every SCalf node (the only rclpy-importing module here).

- `P` describes one parameter: default, description, range; `declare_all` declares a list of
  them with `ParameterDescriptor`s (ranges enforced by rclpy) and returns their values.
- `run_node` is the Jazzy `main()` of every node: init, spin inside try, catch
  KeyboardInterrupt and ExternalShutdownException, and in `finally` destroy the node and
  `try_shutdown`. A bad configuration (`ConfigError`, a rejected parameter, a missing file)
  exits with status 2 and one line that names the file or parameter, not a traceback.
"""

from __future__ import annotations

import contextlib
import faulthandler
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from scalf_description.liveliness import with_lease
from scalf_description.params import RobotParams, default_robot_yaml, load_robot_params


# Every hop that a node reads by stamp and that nothing re-sends after the first command,
# writer and readers: reliable, keep-last 100, transient local. /gait_state and /leg_targets
# (the VMC and the planner), and /torso_state, /joint_states and /foot_contacts as read by
# the FSM and the planner. A match has two sides, discovered separately, and under load the
# writer's side can lag: a volatile writer sends a reader nothing it published before it
# matched that reader, so the VMC waited for the FSM's first /gait_state until input_wait
# ran out (docs/robustness.md, "Late matches"). Transient local hands the reader the
# writer's last 100 samples on match. The estimator's and the VMC's readers of the sensor
# hops stay volatile: the VMC's first command waits for its own matches, and with those
# readers transient local the ROS graph no longer matched the in-process harness on the
# slope.
# Writers and readers also offer and ask for DDS liveliness (scalf_description.liveliness).
LOCKSTEP_QOS = with_lease(QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                     durability=DurabilityPolicy.TRANSIENT_LOCAL))

STOP = threading.Event()  # set by SIGINT / SIGTERM in nodes started through run_node
STOP_DUMP_AFTER = 3.0  # s: stack dump of a node not gone this long after SIGINT (harness: 8 s)
# s: a node's clean-up (destroy_node, try_shutdown: the middleware's part of a stop) that has
# not returned this long after it began dumps its stacks and exits with CLEANUP_HUNG_STATUS.
CLEANUP_LIMIT = 2.0
CLEANUP_HUNG_STATUS = 1  # faulthandler's exit status (dump_traceback_later(exit=True))
NATIVE_STACKS_AFTER = 1.0  # s into a clean-up: gdb (if installed) writes the native stacks
_SPINNING: list[Any] = []  # futures spin_events waits on; a stop signal completes them


def request_stop(*_: Any) -> None:
    """SIGINT / SIGTERM handler: set `STOP` and end the current spin_events wait.

    A node flooded with messages (its callbacks cannot keep up) never leaves the
    EventsExecutor's spin_until_future_complete at its timeout (docs/architecture.md §3);
    completing the future it waits on does end it (the handler runs between two
    callbacks).

    A node still alive `STOP_DUMP_AFTER` s later writes every thread's stack to stderr (its
    log), so a shutdown that hangs names the call it hangs in.

    The handler runs in the main thread between two bytecodes, possibly inside a `with
    lock:` of the very objects it would touch (a Future's lock, which spin_until_future_
    complete takes in add/remove_done_callback; STOP's condition in STOP.wait): taking that
    lock here deadlocks. So a helper thread sets STOP and completes the futures, once the
    main thread has let go of the lock."""
    if not STOP.is_set():
        faulthandler.dump_traceback_later(STOP_DUMP_AFTER, exit=False)
    threading.Thread(target=_end_spinning, name="request_stop", daemon=True).start()


def _end_spinning() -> None:
    """Set STOP and complete every future spin_events waits on (request_stop's thread)."""
    STOP.set()
    for future in list(_SPINNING):
        if not future.done():
            future.set_result(None)


class ConfigError(Exception):
    """A configuration problem the user must fix; the message names the file or parameter."""


@dataclass(frozen=True)
class P:
    """One declared parameter."""

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    read_only: bool = False


def _descriptor(p: P) -> ParameterDescriptor:
    d = ParameterDescriptor(description=p.description, read_only=p.read_only)
    if p.lo is not None and p.hi is not None:
        if isinstance(p.default, bool):
            pass
        elif isinstance(p.default, int):
            d.integer_range = [IntegerRange(from_value=int(p.lo), to_value=int(p.hi), step=0)]
        elif isinstance(p.default, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(p.lo),
                                                         to_value=float(p.hi), step=0.0)]
    return d


def declare_all(node: Node, params: list[P]) -> dict[str, Any]:
    """Declare every parameter with its descriptor and return {name: value}."""
    values: dict[str, Any] = {}
    for p in params:
        try:
            values[p.name] = node.declare_parameter(p.name, p.default, _descriptor(p)).value
        except (InvalidParameterValueException, InvalidParameterTypeException,
                ParameterUninitializedException) as exc:
            if isinstance(exc, InvalidParameterTypeException):
                why = f" (expected {type(p.default).__name__}, as its default {p.default!r})"
            else:
                why = f" (allowed range [{p.lo}, {p.hi}])" if p.lo is not None else ""
            raise ConfigError(f"parameter '{p.name}' of node '{node.get_name()}' is invalid"
                              f"{why}: {exc}") from None
        if isinstance(values[p.name], float) and values[p.name] != values[p.name]:
            raise ConfigError(f"parameter '{p.name}' of node '{node.get_name()}' is NaN")
    return values


def robot_params_param() -> P:
    """The parameter every node uses to find the one robot parameter file."""
    return P("robot_params_file", "", "path of the robot parameter file "
             "(default: share/scalf_description/config/robot.yaml)", read_only=True)


def load_robot(path: str) -> RobotParams:
    """Load the robot parameter file, turning problems into a `ConfigError`."""
    target = path or str(default_robot_yaml())
    try:
        return load_robot_params(target)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"robot parameter file '{target}': {exc}") from None


def one_line(text: str) -> str:
    """`text` on one line: its non-blank lines joined with '; ' (YAML errors span lines)."""
    return "; ".join(part.strip() for part in str(text).splitlines() if part.strip())


def check_params_files(argv: list[str]) -> None:
    """Raise `ConfigError` naming a `--params-file` of `argv` that is missing or not YAML.

    rcl would reject it too, but in two lines ("Failed to parse global arguments" and its
    parser's position); this names the file and the YAML problem in one."""
    import yaml

    for flag, path in zip(argv, argv[1:]):
        if flag != "--params-file":
            continue
        try:
            with open(path, encoding="utf-8") as fh:
                yaml.safe_load(fh)
        except OSError as exc:
            raise ConfigError(f"parameter file '{path}': {exc.strerror or exc}") from None
        except yaml.YAMLError as exc:
            raise ConfigError(f"parameter file '{path}': not valid YAML: {exc}") from None


def run_node(make_node: Callable[[], Node], spin: Callable[[Node], None] | None = None,
             args: list[str] | None = None) -> None:
    """Jazzy main(): init, spin in try, clean shutdown; config errors exit 2 in one line.

    SIGINT and SIGTERM set `STOP`; `spin` must return when it is set (spin_events does)."""
    try:
        check_params_files(list(sys.argv if args is None else args))
    except ConfigError as exc:
        print(f"[FATAL] {one_line(str(exc))}", file=sys.stderr)
        sys.exit(2)
    try:
        # Our own SIGINT/SIGTERM handling: the signal only sets STOP, and spin_events returns
        # between callbacks, so no callback is cut by a KeyboardInterrupt at shutdown.
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, request_stop)
    except Exception as exc:  # noqa: BLE001 - rcl reports bad --params-file etc. here
        print(f"[FATAL] could not start: {one_line(str(exc))}", file=sys.stderr)
        sys.exit(2)
    node = None
    code = 0
    try:
        node = make_node()
        with _profiled(node.get_name()):
            if spin is None:
                rclpy.spin(node)
            else:
                spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigError as exc:
        print(f"[FATAL] {one_line(str(exc))}", file=sys.stderr)
        code = 2
    finally:
        with bounded_cleanup():
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    if code:
        sys.exit(code)


@contextlib.contextmanager
def bounded_cleanup() -> Iterator[None]:
    """Bound the clean-up that follows the spin (destroy_node, try_shutdown): rmw's part of
    it can hang (`_start_cleanup_watch`). Every node's main() wraps its clean-up in it."""
    watcher = _start_cleanup_watch()
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()
        if watcher is not None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(watcher.pid, signal.SIGKILL)  # sh and its sleep
            watcher.wait()


def _start_cleanup_watch() -> subprocess.Popen | None:
    """Arm the clean-up's bound; start the native-stack watcher if gdb is installed.

    A CI run's estimator hung for more than 5 s in `destroy_node` (rmw_destroy_node, state
    R) after its spin had returned (docs/robustness.md, "A hang in the middleware's
    clean-up"). From here on nothing of the node's own runs, so a clean-up still running
    CLEANUP_LIMIT s later writes every Python stack and exits with CLEANUP_HUNG_STATUS.
    faulthandler's timer is a C thread: it fires even while the main thread holds the GIL in
    C++. If gdb is installed, a watcher started here writes the native stacks of a clean-up
    still running after NATIVE_STACKS_AFTER s (the only way to see where rmw hangs); it is
    killed when the clean-up returns."""
    faulthandler.dump_traceback_later(CLEANUP_LIMIT, exit=True)  # replaces STOP_DUMP_AFTER
    gdb = shutil.which("gdb")
    if gdb is None:
        return None
    pid = os.getpid()
    # The watcher shares the node's stderr (and its file offset: the dump lands in order).
    script = (f"sleep {NATIVE_STACKS_AFTER}; kill -0 {pid} 2>/dev/null || exit 0; "
              f"echo 'clean-up of pid {pid} still running: native stacks (gdb)' >&2; "
              f"exec {gdb} -p {pid} -batch -ex 'thread apply all bt' >&2 2>/dev/null")
    try:
        return subprocess.Popen(["sh", "-c", script], stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, start_new_session=True)
    except OSError:
        return None


def cleanup_hung(status: int | None, log: str) -> bool:
    """True if a node's exit `status` and `log` say its clean-up hung and `bounded_cleanup`
    ended it: the stack dump's innermost frames are destroy_node or try_shutdown."""
    if status != CLEANUP_HUNG_STATUS or "Timeout (" not in log:
        return False
    dump = log[log.rindex("Timeout ("):]
    return " in destroy_node" in dump or " in try_shutdown" in dump


@contextlib.contextmanager
def _profiled(name: str) -> Iterator[None]:
    """With SCALF_PROFILE=DIR set, cProfile the spin and write DIR/<node name>.prof at exit
    (CPU time; scripts/bench.sh --profile; read with `python -m pstats`)."""
    out = os.environ.get("SCALF_PROFILE")
    if not out:
        yield
        return
    import cProfile

    prof = cProfile.Profile(time.process_time)  # CPU time: not the waits of 2 cores
    prof.enable()
    try:
        yield
    finally:
        prof.disable()
        os.makedirs(out, exist_ok=True)
        prof.dump_stats(os.path.join(out, f"{name}.prof"))


def spin_events(node: Node) -> None:
    """Spin with rclpy's EventsExecutor (lowest latency here), else SingleThreadedExecutor.

    SCALF_EXECUTOR=single in the environment picks SingleThreadedExecutor: a way to tell an
    executor problem from a middleware one (docs/robustness.md, the lockstep stalls).
    """
    executor: Any = None
    if os.environ.get("SCALF_EXECUTOR", "events") != "single":
        try:
            from rclpy.experimental import EventsExecutor
            executor = EventsExecutor()
        except ImportError:  # pragma: no cover - older rclpy
            pass
    if executor is None:
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor()
    executor.add_node(node)
    from rclpy.task import Future

    never = Future()
    _SPINNING.append(never)
    try:
        # EventsExecutor.spin() does not return on SIGINT (docs/architecture.md §3), and
        # spin_once() pays Python overhead per event: spin_until_future_complete on a future
        # that only a stop signal completes (request_stop) dispatches events natively and
        # returns every 0.1 s while idle (or raises ExternalShutdownException on shutdown,
        # which run_node handles).
        while node.context.ok() and not STOP.is_set():
            try:
                executor.spin_until_future_complete(never, timeout_sec=0.1)
            except Exception as exc:  # noqa: BLE001 - a callback racing the SIGINT shutdown
                if node.context.ok() or isinstance(exc, (KeyboardInterrupt,
                                                         ExternalShutdownException)):
                    raise
                break
    finally:
        _SPINNING.remove(never)
        executor.shutdown()


def stamp_to_ns(stamp: Any) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int, stamp: Any) -> Any:
    """Fill a builtin_interfaces/Time from integer nanoseconds and return it."""
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)
    return stamp


def yaml_comments(path: str) -> dict[str, str]:
    """Map `key` -> its trailing `# comment` in a YAML file (descriptions of parameters)."""
    out: dict[str, str] = {}
    try:
        lines = open(path, encoding="utf-8").read().splitlines()
    except OSError:
        return out
    for line in lines:
        body, _, comment = line.partition("#")
        if ":" in body and comment.strip():
            key = body.split(":", 1)[0].strip()
            if key and not key.startswith("-"):
                out[key] = comment.strip()
    return out


def declare_dataclass(node: Node, cls: type, yaml_path: str,
                      ranges: dict[str, tuple[float, float]] | None = None) -> Any:
    """Declare one parameter per field of the config dataclass `cls` and build it.

    Defaults come from the dataclass, descriptions from the comments in `yaml_path` (the
    package's config file, which documents units); `ranges` adds numeric ranges.
    """
    import dataclasses

    comments = yaml_comments(yaml_path)
    ranges = ranges or {}
    specs = []
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        if isinstance(default, tuple):
            default = [float(x) for x in default]
        lo, hi = ranges.get(f.name, (None, None))
        specs.append(P(f.name, default, comments.get(f.name, f.name), lo, hi))
    values = declare_all(node, specs)
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"parameters of node '{node.get_name()}': {exc}") from None


def share_file(package: str, relative: str) -> str:
    """Path of an installed file of a package (for default config paths)."""
    from ament_index_python.packages import get_package_share_directory

    return str(Path(get_package_share_directory(package)) / relative)


def declare_nested(node: Node, prefix: str, defaults: dict[str, Any],
                   description: str) -> dict[str, Any]:
    """Declare every leaf of a nested mapping as `prefix.a.b` and return the nested values.

    `defaults` is the mapping read from the package's own config file (so the file stays the
    one place that documents each value); --params-file overrides apply as usual.
    """
    out: dict[str, Any] = {}
    for key, value in defaults.items():
        name = f"{prefix}.{key}"
        if isinstance(value, dict):
            out[key] = declare_nested(node, name, value, description)
        else:
            if isinstance(value, list) and value and all(isinstance(v, (int, float))
                                                         for v in value):
                value = [float(v) for v in value]
            out[key] = declare_all(node, [P(name, value, f"{description}: {name}")])[name]
    return out


def load_ros_params_section(path: str, section: str) -> dict[str, Any]:
    """The `section` mapping under `/**` (or any node) `ros__parameters` of a params file."""
    import yaml

    try:
        with open(path, encoding="utf-8") as fh:
            doc = yaml.safe_load(fh)
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"parameter file '{path}': {exc}") from None
    for value in (doc or {}).values():
        if isinstance(value, dict) and isinstance(value.get("ros__parameters"), dict):
            params = value["ros__parameters"]
            if section in params and isinstance(params[section], dict):
                return params[section]
    raise ConfigError(f"parameter file '{path}': no '{section}' mapping under ros__parameters")
