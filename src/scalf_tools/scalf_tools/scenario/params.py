"""The parameters each node declares, read from its source and installed config file (not
imported: no rclpy); scenario parameters are checked against them and kept in their type."""

from __future__ import annotations

import ast
import functools
import importlib.util
from pathlib import Path
from typing import Any

from scalf_tools.scenario.model import NODE_PACKAGES
from scalf_tools.scenario.validate import ScenarioError, number, where


def installed_config(pkg: str, exe: str) -> Path | None:
    """The installed `<share>/config/<exe>.yaml` of a package (what `ros2 run` nodes read)."""
    try:
        from ament_index_python.packages import get_package_share_directory

        cfg = Path(get_package_share_directory(pkg)) / "config" / f"{exe}.yaml"
    except (ImportError, LookupError, ValueError):
        return None
    return cfg if cfg.is_file() else None


def profile_config(pkg: str, exe: str, profile: str) -> Path | None:
    """The parameter file a node runs with on the sim profile's robot, on top of its
    `<exe>.yaml`: the installed `<share>/config/<exe>.<profile>.yaml`, else the source
    tree's; None if the node has none for that profile (docs/sim_profiles.md)."""
    name = f"{exe}.{profile}.yaml"
    base = installed_config(pkg, exe)
    if base is not None and (base.parent / name).is_file():
        return base.parent / name
    src = _module_file(f"{pkg}.{exe}_node")
    if src is not None and (src.parents[1] / "config" / name).is_file():
        return src.parents[1] / "config" / name
    return None


def profile_params(node: str, profile: str) -> dict[str, Any]:
    """{parameter: value} of a node's profile file (`profile_config`), nested keys joined
    with '.'; {} without one. ScenarioError on a key the node does not declare."""
    import yaml

    cfg = profile_config(NODE_PACKAGES[node], node, profile)
    if cfg is None:
        return {}
    try:
        doc = yaml.safe_load(cfg.read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ScenarioError(f"{cfg}: {exc}") from None
    return {k: param_value(v, node, k, str(cfg), k) for k, v in _ros_leaves(doc).items()}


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


def _ros_leaves(doc: dict[str, Any]) -> dict[str, Any]:
    """The leaves of every `<node>: ros__parameters:` section of a parameter file."""
    out: dict[str, Any] = {}
    for section in doc.values():
        if isinstance(section, dict) and isinstance(section.get("ros__parameters"), dict):
            out.update(_yaml_leaves(section["ros__parameters"]))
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
    out.update(_ros_leaves(doc))
    return tuple(out.items())


def declared_params(node: str) -> dict[str, Any]:
    """{parameter: default} of every parameter a node (NODES) declares; {} if not found.

    Read, not imported (no rclpy): the literal `P(name, default, ...)` entries of
    `<pkg>/<node>_node.py` and the leaves of its installed `config/<node>.yaml` (nested keys
    joined with '.'). The type of a default is the parameter's type.
    """
    return dict(_declared(node))


def param_value(v: Any, node: str, name: str, src: str, key: str) -> Any:
    """`v` in the type node parameter `name` is declared with; ScenarioError if it is not."""
    declared = declared_params(node)
    if not declared:
        raise ScenarioError(f"{where(src, key)}: cannot check it: the parameters of node "
                            f"'{node}' ({NODE_PACKAGES[node]}) are not found")
    if name not in declared:
        raise ScenarioError(f"{where(src, key)}: node '{node}' declares no such parameter")
    if not isinstance(v, (bool, int, float, str)):
        raise ScenarioError(f"{where(src, key)} must be a scalar, got {v!r}")
    default = declared[name]
    what = f"({node} parameter '{name}' is"
    if isinstance(default, bool):
        if not isinstance(v, bool):
            raise ScenarioError(f"{where(src, key)} must be true or false {what} a bool), "
                                f"got {v!r}")
    elif isinstance(default, int):
        if isinstance(v, bool) or not isinstance(v, int):
            raise ScenarioError(f"{where(src, key)} must be an integer {what} an integer), "
                                f"got {v!r}")
    elif isinstance(default, float):
        v = number(v, src, key)
    elif isinstance(default, str):
        if not isinstance(v, str):
            raise ScenarioError(f"{where(src, key)} must be a string {what} a string), "
                                f"got {v!r}")
    else:
        raise ScenarioError(f"{where(src, key)}: {node} parameter '{name}' is a "
                            f"{type(default).__name__}; a scenario sets scalars only")
    return v
