"""The one loader of the cores' config dataclasses and of their parameter files (no rclpy).

A core config (GaitFsmConfig, TerrainAheadConfig, PlannerConfig, EstimatorConfig, VmcGains,
StatePublisherConfig) is a dataclass whose field names are the parameter names of its
package's config/<node>.yaml. Each core's loader is three calls here:

- `read_params_file`: the YAML mapping of a parameter file (default: the package's, from
  `scalf_description.params.package_config`: the installed share dir, else the source tree);
- `params_section`: the parameters in it, under the ROS 2 layout `<node>: ros__parameters:`
  or a flat mapping;
- `config_from_mapping`: the dataclass from {field: value}, each value checked against its
  field (annotation bool / int / float / str, else the default's type): a bool, a string,
  an integer, a number (a float field's int becomes a float), a list of numbers (a tuple of
  floats, the default's length) or a nested dataclass (a mapping of its fields). Unknown
  keys are errors unless `ignore` names them; then the config's validate(), if it has one.

A node's own parameters in the same file (not core config; read by the in-process harness:
EstimatorNodeParams, VmcNodeParams) are a dataclass without defaults, built with
`required_config` from the entries of the section that are its fields, every one required.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Callable, Collection, Mapping, Sequence, TypeVar

T = TypeVar("T")
_SCALARS: dict[str, type] = {"bool": bool, "int": int, "float": float, "str": str}


def read_params_file(path: str | Path | None, default: Callable[[], Path],
                     what: str = "parameter file") -> tuple[Path, Mapping[str, Any]]:
    """(path, mapping) of a YAML parameter file; `path` None or "": `default()`.

    FileNotFoundError "<what> not found: <path>"; ValueError naming the file if it is not
    YAML or not a mapping."""
    import yaml

    p = Path(path) if path else default()
    if not p.is_file():
        raise FileNotFoundError(f"{what} not found: {p}")
    try:
        with p.open("r", encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
    except yaml.YAMLError as exc:
        raise ValueError(f"{p}: not valid YAML: {exc}") from exc
    if not isinstance(data, Mapping):
        raise ValueError(f"{p}: expected a mapping '/**: ros__parameters:'")
    return p, data


def params_section(data: Any, nodes: Sequence[str] | None = ("/**",), *,
                   where: str = "parameters", required: bool = False) -> Mapping[str, Any]:
    """The parameters of a parameter-file mapping: `data[node]` for the first of `nodes`
    that `data` maps (None: the first key whose value holds `ros__parameters`), then its
    `ros__parameters` if it has one; else `data` itself, a flat mapping (ValueError with
    `required`). ValueError naming `where` if a level is not a mapping."""
    if not isinstance(data, Mapping):
        raise ValueError(f"{where}: expected a mapping, got {type(data).__name__}")
    if nodes is None:
        nodes = [k for k, v in data.items() if isinstance(v, Mapping)
                 and "ros__parameters" in v][:1]
    for node in nodes:
        if isinstance(data.get(node), Mapping):
            data = data[node]
            break
    if "ros__parameters" in data:
        data = data["ros__parameters"]
        if not isinstance(data, Mapping):
            raise ValueError(f"{where}: ros__parameters must be a mapping, got {data!r}")
    elif required:
        raise ValueError(f"{where}: no ros__parameters section")
    return data


def config_from_mapping(cls: type[T], values: Any, *, label: str | None = None,
                        ignore: Collection[str] = (), prefix: str = "",
                        to_float: bool = True, check: bool = True) -> T:
    """The dataclass `cls` from {field: value}; fields not given keep their defaults.

    ValueError "<label>: ..." (label: the class name) on a key that is neither a field nor
    in `ignore` (all of them, sorted, prefixed with `prefix`) and on a value of the wrong
    type (named `<prefix><key>`, nested fields `<prefix><key>.<field>`). `to_float` False
    keeps a float field's int as given. `check`: then call cfg.validate() if it exists
    (nested dataclasses are left to their parent's validate())."""
    label = cls.__name__ if label is None else label
    if not isinstance(values, Mapping):
        raise ValueError(f"{label}: expected a mapping, got {type(values).__name__}")
    cfg = _build(cls, values, None, label, prefix, ignore, to_float)
    if check and callable(getattr(cfg, "validate", None)):
        cfg.validate()
    return cfg


def required_config(cls: type[T], values: Mapping[str, Any], *, label: str) -> T:
    """The dataclass `cls` from the entries of `values` that are its fields (others are left
    alone); ValueError "<label>: missing parameters [...]" if one is not there, and on a
    value of the wrong type as `config_from_mapping`."""
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    missing = [n for n in names if n not in values]
    if missing:
        raise ValueError(f"{label}: missing parameters {missing}")
    return config_from_mapping(cls, {n: values[n] for n in names}, label=label)


def _build(cls: type[T], values: Mapping[str, Any], base: Any, label: str, prefix: str,
           ignore: Collection[str], to_float: bool) -> T:
    known = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted((k for k in values if k not in known and k not in ignore), key=str)
    if unknown:
        raise ValueError(f"{label}: unknown parameters {[f'{prefix}{k}' for k in unknown]}")
    kw = {k: _value(known[k], v, f"{prefix}{k}", label, to_float)
          for k, v in values.items() if k in known}
    return dataclasses.replace(base, **kw) if base is not None else cls(**kw)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _value(f: dataclasses.Field, v: Any, name: str, label: str, to_float: bool) -> Any:
    """`v` checked (and converted) for field `f`."""
    if f.default is not dataclasses.MISSING:
        default = f.default
    elif f.default_factory is not dataclasses.MISSING:
        default = f.default_factory()
    else:
        default = dataclasses.MISSING
    kind = _SCALARS.get(f.type if isinstance(f.type, str) else getattr(f.type, "__name__", ""))
    if kind is None:
        kind = next((t for t in (bool, str, int, float) if isinstance(default, t)), None)
    if kind is bool or kind is str:
        if not isinstance(v, kind):
            raise ValueError(f"{label}: {name} must be a "
                             f"{'bool' if kind is bool else 'string'}, got {v!r}")
        return v
    if kind is int:
        if isinstance(v, float) and v.is_integer():
            return int(v)
        if not _is_number(v) or isinstance(v, float):
            raise ValueError(f"{label}: {name} must be an integer, got {v!r}")
        return v
    if kind is float:
        if not _is_number(v):
            raise ValueError(f"{label}: {name} must be a number, got {v!r}")
        return float(v) if to_float else v
    if dataclasses.is_dataclass(default):
        if not isinstance(v, Mapping):
            raise ValueError(f"{label}: {name} must be a mapping, got {v!r}")
        return _build(type(default), v, default, label, f"{name}.", (), to_float)
    if isinstance(default, (tuple, list)):
        if not isinstance(v, (list, tuple)) or len(v) != len(default) \
                or not all(_is_number(x) for x in v):
            raise ValueError(f"{label}: {name} must be a list of {len(default)} numbers, "
                             f"got {v!r}")
        return tuple(float(x) for x in v)
    return v  # no default and no scalar annotation: not checked


__all__ = ["config_from_mapping", "params_section", "read_params_file", "required_config"]
