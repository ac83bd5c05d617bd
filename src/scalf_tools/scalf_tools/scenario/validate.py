"""`ScenarioError` and the value checks of the scenario parsers: each names the file and
the key of a bad value (no rclpy)."""

from __future__ import annotations

import math
from typing import Any


class ScenarioError(ValueError):
    """A scenario file is invalid; the message names the file and the key."""



def where(src: str, key: str) -> str:
    return f"{src}: '{key}'" if src else f"'{key}'"


def number(v: Any, src: str, key: str, lo: float | None = None, hi: float | None = None,
         lo_open: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ScenarioError(f"{where(src, key)} must be a finite number, got {v!r}")
    v = float(v)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ScenarioError(f"{where(src, key)} must be {'>' if lo_open else '>='} {lo:g}, "
                            f"got {v:g}")
    if hi is not None and v > hi:
        raise ScenarioError(f"{where(src, key)} must be <= {hi:g}, got {v:g}")
    return v


def mapping(v: Any, src: str, key: str) -> dict[str, Any]:
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise ScenarioError(f"{where(src, key)} must be a mapping, got {type(v).__name__}")
    for k in v:
        if not isinstance(k, str):
            raise ScenarioError(f"{where(src, key)} has a non-string key {k!r}")
    return v


def unknown(d: dict[str, Any], allowed: tuple[str, ...] | list[str], src: str,
             key: str) -> None:
    bad = [k for k in d if k not in allowed]
    if bad:
        raise ScenarioError(f"{where(src, f'{key}.{bad[0]}' if key else bad[0])}: unknown key; "
                            f"known: {', '.join(allowed) or '(none)'}")


def vec3(v: Any, src: str, key: str) -> tuple[float, float, float]:
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise ScenarioError(f"{where(src, key)} must be a list of 3 numbers, got {v!r}")
    return tuple(number(x, src, f"{key}[{i}]") for i, x in enumerate(v))  # type: ignore
