"""A scenario's node parameters as the in-process harness's arguments and core configs
(no rclpy).

Each node's effective parameters are what `ros2 run` gives it: the declared defaults and its
installed config/<node>.yaml (`scenario.params.declared_params`), then its
config/<node>.<profile>.yaml for the sim profile's robot if it has one
(`scenario.params.profile_params`), then the scenario's `world_params` / `params` (and a
caller's overrides). They reach the cores as the nodes pass
them: the config keys through the cores' own loaders (`GaitFsmConfig.from_mapping`,
`PlannerConfig.from_mapping`, `EstimatorConfig.from_dict`, `vmc_gains_from_dict`), the sim's
world parameters renamed as `sim_node.py` does. A parameter the harness cannot honour raises
`InProcessUnsupported` naming it; one with no meaning without DDS and wall-clock timing
(timeouts, frame ids, the viewer) is listed in `InProcessSetup.ignored`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

from scalf_description.config_loader import required_config
from scalf_estimator.estimator_config import EstimatorNodeParams
from scalf_sim.profile import SECTION as PROFILE_SECTION, profile_from_params
from scalf_sim.sim_params import IMU_NOISE_PARAMS
from scalf_tools.scenario.model import NODES, WORLD_PARAMS, Scenario
from scalf_tools.scenario.params import declared_params, param_value, profile_params
from scalf_tools.scenario.validate import ScenarioError, where
from scalf_vmc.vmc_core import VmcNodeParams

# world -> {sim parameter: SimCore / mjcf world keyword}, as scalf_sim/sim_node.py passes them
# (every one, with the node's value: the mjcf defaults differ, e.g. rough seed 0 vs 1).
WORLD_KWARGS: dict[str, dict[str, str]] = {
    "flat": {}, "block": {},
    "slope": {"slope_deg": "slope_deg", "friction": "friction"},
    "rough": {"rough_seed": "seed", "rough_amplitude": "amplitude", "rough_length": "length",
              "rough_width": "width", "friction": "friction"},
    "pendulum": {"pendulum_mass": "pendulum_mass", "pendulum_height": "pivot_height",
                 "pendulum_x": "pivot_x"},
}
# Parameters whose value the harness fixes: node -> {name: (harness value, why)}
FIXED: dict[str, dict[str, tuple[Any, str]]] = {
    "sim": {"mode": ("lockstep", "the harness runs in lockstep"),
            "model_file": ("", "the harness builds the generated world"),
            "robot_params_file": ("", "the harness reads the installed robot.yaml"),
            "fault_imu_dropout_prob": (0.0, "fault injection is the sim node's, not SimCore's"),
            "fault_contact_foot": (-1, "fault injection is the sim node's, not SimCore's")},
    "estimator": {"robot_params_file": ("", "the harness reads the installed robot.yaml"),
                  "use_gait_state": (False, "the harness does not feed the planned stance "
                                            "to the contact trust"),
                  "flag_min_load": (0.5, "the harness has no contact-flag fault check")},
    "vmc": {"robot_params_file": ("", "the harness reads the installed robot.yaml"),
            "lockstep_inputs": (True, "the harness always uses the tick k-1 gait inputs"),
            "expect_gait_inputs": (True, "the harness always uses the tick k-1 gait inputs"),
            "test_qp_fail_ticks": (0, "the QP failure test hook is the VMC node's")},
    "planner": {"robot_params_file": ("", "the harness reads the installed robot.yaml")},
    "gait_fsm": {},
}
# Parameters without meaning in one process without DDS: node -> {name: why}
NO_EFFECT: dict[str, dict[str, str]] = {
    "sim": dict.fromkeys(("command_timeout", "resend_period", "resume_window", "damping_kd"),
                         "commands never time out in-process")
    | dict.fromkeys(("odom_frame", "base_frame", "imu_frame", "range_frame"), "frame id")
    | dict.fromkeys(("viewer", "viewer_rate", "realtime_stats_period"), "no viewer, lockstep")
    | dict.fromkeys(("fault_start", "fault_contact_mode", "fault_contact_prob"),
                    "no fault is injected")
    | {"stop_after": "the run lasts the scenario's duration"},
    "estimator": {"odom_frame": "frame id", "base_frame": "frame id",
                  "swing_contact_trust": "used with use_gait_state only"},
    "vmc": dict.fromkeys(("input_timeout", "input_wait", "torso_state_wait", "start_settle",
                          "start_wait"), "inputs are never late in-process")
    | {"base_frame": "frame id", "test_qp_fail_at": "used with test_qp_fail_ticks only"},
    "planner": {}, "gait_fsm": {},
}
# Node-level parameters (not core config keys) that the harness takes; the estimator's and
# the VMC's own: InProcessHarness(estimator_node_params=..., vmc_node_params=...).
SIM_TAKEN = frozenset({"world", "control_rate", "physics_rate", "spawn", "spawn_drop", "seed",
                       "profile",
                       "disturbance_duration", "disturbance_max_force",
                       "disturbance_max_torque", "disturbance_max_pending", *IMU_NOISE_PARAMS,
                       *(n for w in WORLD_KWARGS.values() for n in w)})
NODE_TAKEN = {"estimator": {"control_rate", *(f.name for f in fields(EstimatorNodeParams))},
              "gait_fsm": {"control_rate"}, "planner": set(),
              "vmc": {"control_rate", *(f.name for f in fields(VmcNodeParams))}}


class InProcessUnsupported(ScenarioError):
    """A scenario parameter or event the in-process harness cannot run as the graph would."""


@dataclass
class InProcessSetup:
    """Everything the harness is built from, with the node values it came from."""

    harness_kwargs: dict[str, Any]                      # InProcessHarness(...) arguments
    fsm_config: Any                                     # GaitFsmConfig
    planner_config: Any                                 # PlannerConfig
    estimator_config: Any                               # EstimatorConfig
    vmc_gains: Any                                      # VmcGains
    push_duration: float                                # the sim's disturbance_duration [s]
    push_limits: tuple[float, float, int]               # max force [N], torque [N m], pending
    ignored: dict[str, str] = field(default_factory=dict)   # "node.name" -> why


def _unsupported(src: str, key: str, why: str) -> InProcessUnsupported:
    return InProcessUnsupported(f"{where(src, key)}: not supported in the in-process "
                                f"harness ({why})")


def node_values(sc: Scenario, overrides: dict[str, dict[str, Any]] | None = None
                ) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, str]]]:
    """Per node: the effective parameters, and the keys the scenario (or `overrides`) set,
    each with the scenario key it came from (for error messages)."""
    for node in overrides or {}:
        if node not in NODES:
            raise ScenarioError(f"overrides: unknown node {node!r}; known: {', '.join(NODES)}")
    values: dict[str, dict[str, Any]] = {}
    keys: dict[str, dict[str, str]] = {}
    for node in NODES:
        declared = declared_params(node)
        if not declared:
            raise ScenarioError(f"{sc.source}: the parameters of node '{node}' are not found")
        values[node], keys[node] = dict(declared), {}
        if node == "sim":
            for k in sc.world_params:
                keys[node][WORLD_PARAMS[sc.world][k]] = f"world_params.{k}"
            values[node].update(sc.sim_params())
        else:
            robot = profile_params(node, sc.profile)
            values[node].update(robot)
            keys[node].update({k: f"config/{node}.{sc.profile}.yaml: {k}" for k in robot})
            values[node].update(sc.params.get(node, {}))
        keys[node].update({k: f"params.{node}.{k}" for k in sc.params.get(node, {})})
        for k, v in (overrides or {}).get(node, {}).items():
            values[node][k] = param_value(v, node, k, "overrides", f"{node}.{k}")
            keys[node][k] = f"overrides.{node}.{k}"
    return values, keys


def _nested(flat: dict[str, Any]) -> dict[str, Any]:
    """{'torso.k_x': 1.0} -> {'torso': {'k_x': 1.0}}."""
    out: dict[str, Any] = {}
    for key, v in flat.items():
        *parents, leaf = key.split(".")
        d = out
        for p in parents:
            d = d.setdefault(p, {})
        d[leaf] = v
    return out


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out.get(k, {}), v) if isinstance(v, dict) else v
    return out


def _core_config(node: str, cls: type, loaded: Any, set_keys: dict[str, str],
                 vals: dict[str, Any], src: str) -> Any:
    """The core config the node builds: its loader's (defaults + config file) with the set
    keys that are config fields, through the core's own constructor."""
    import dataclasses

    names = {f.name for f in dataclasses.fields(cls)}
    over = {k: vals[k] for k in set_keys if k in names}
    base = {f: getattr(loaded, f) for f in names}
    build = getattr(cls, "from_mapping", None) or cls.from_dict
    try:
        return build({**base, **over})
    except (ValueError, TypeError) as exc:
        raise ScenarioError(f"{src}: the {node} rejects its parameters: {exc}") from None


def _vmc_gains(set_keys: dict[str, str], vals: dict[str, Any], src: str) -> Any:
    """VmcGains as the VMC node builds them: config/vmc.yaml's `vmc:` gains with the set
    `vmc.*` keys, through vmc_gains_from_dict."""
    import dataclasses

    from scalf_vmc.vmc_core import load_vmc_gains, vmc_gains_from_dict

    over = _nested({k[len("vmc."):]: vals[k] for k in set_keys if k.startswith("vmc.")})
    try:
        return vmc_gains_from_dict(_merge(dataclasses.asdict(load_vmc_gains()), over),
                                   "vmc parameters")
    except (ValueError, TypeError) as exc:
        raise ScenarioError(f"{src}: the VMC rejects its parameters: {exc}") from None


def profile_vmc_gains(profile: str) -> Any:
    """VmcGains of the VMC node on a sim profile's robot: config/vmc.yaml with its
    config/vmc.<profile>.yaml (`profile_params`), as the scenario runners start it."""
    robot = profile_params("vmc", profile)
    return _vmc_gains(dict.fromkeys(robot, ""), robot, f"config/vmc.{profile}.yaml")


def _node_params(cls: type, node: str, vals: dict[str, Any], src: str) -> Any:
    """A node's own parameters the harness takes (EstimatorNodeParams, VmcNodeParams), with
    the node's values."""
    try:
        return required_config(cls, vals, label=f"{node} parameters")
    except ValueError as exc:
        raise ScenarioError(f"{src}: {exc}") from None


def build_setup(sc: Scenario, seed: int | None = None,
                overrides: dict[str, dict[str, Any]] | None = None) -> InProcessSetup:
    """The harness arguments and core configs of a scenario; `seed` replaces the sim's
    `seed` (the IMU noise generator). Raises InProcessUnsupported naming a parameter."""
    from scalf_estimator.estimator_config import EstimatorConfig, load_estimator_config
    from scalf_gait_fsm.gait_config import GaitFsmConfig, load_gait_fsm_config
    from scalf_planner.planner_core import PlannerConfig, load_planner_config

    vals, keys = node_values(sc, overrides)
    src = sc.source
    ignored: dict[str, str] = {}
    cores = {"estimator": EstimatorConfig, "gait_fsm": GaitFsmConfig,
             "planner": PlannerConfig}
    for node in NODES:
        for k, (v, why) in FIXED[node].items():
            if k in vals[node] and vals[node][k] != v:
                raise _unsupported(src, keys[node].get(k, f"{node}.{k}"),
                                   f"{why}; only {v!r}, got {vals[node][k]!r}")
        for k, key in keys[node].items():
            if k in NO_EFFECT[node]:
                ignored[f"{node}.{k}"] = NO_EFFECT[node][k]
                continue
            if k in FIXED[node] or k in (SIM_TAKEN if node == "sim" else NODE_TAKEN[node]):
                continue
            if node == "sim" and k.startswith(f"{PROFILE_SECTION}."):
                continue
            if node == "vmc" and k.startswith("vmc."):
                continue
            if node in cores and k in cores[node].__dataclass_fields__:
                continue
            raise _unsupported(src, key, "the in-process runner does not know where this "
                               "parameter goes")
    s = vals["sim"]
    rate = float(s["control_rate"])
    for node in ("estimator", "gait_fsm", "vmc"):   # their first dt: the sim's period
        if not math.isclose(float(vals[node]["control_rate"]), rate):
            raise _unsupported(src, keys[node].get("control_rate", f"{node}.control_rate"),
                               f"every core starts at the sim's control_rate {rate:g} Hz, "
                               f"got {vals[node]['control_rate']:g}")
    world = s["world"]
    if world not in WORLD_KWARGS:
        raise ScenarioError(f"{where(src, keys['sim'].get('world', 'world'))}: unknown "
                            f"world {world!r}")
    kwargs = {"world": world,
              # friction 0 is "the world's own" (drawn in the realistic profile): not passed
              "world_params": {kw: s[name] for name, kw in WORLD_KWARGS[world].items()
                               if not (name == "friction" and s[name] == 0.0)},
              "profile": profile_from_params(s),
              "control_rate": rate, "physics_rate": float(s["physics_rate"]),
              "spawn": s["spawn"], "spawn_drop": float(s["spawn_drop"]),
              "imu_noise": {kw: float(s[name]) for name, kw in IMU_NOISE_PARAMS.items()},
              "seed": int(s["seed"] if seed is None else seed),
              "estimator_node_params": _node_params(EstimatorNodeParams, "estimator",
                                                    vals["estimator"], src),
              "vmc_node_params": _node_params(VmcNodeParams, "VMC", vals["vmc"], src)}
    return InProcessSetup(
        harness_kwargs=kwargs,
        fsm_config=_core_config("gait FSM", GaitFsmConfig, load_gait_fsm_config(),
                                keys["gait_fsm"], vals["gait_fsm"], src),
        planner_config=_core_config("planner", PlannerConfig, load_planner_config(),
                                    keys["planner"], vals["planner"], src),
        estimator_config=_core_config("estimator", EstimatorConfig, load_estimator_config(),
                                      keys["estimator"], vals["estimator"], src),
        vmc_gains=_vmc_gains(keys["vmc"], vals["vmc"], src),
        push_duration=float(s["disturbance_duration"]),
        push_limits=(float(s["disturbance_max_force"]), float(s["disturbance_max_torque"]),
                     int(s["disturbance_max_pending"])),
        ignored=ignored)
