"""Robot parameters of SCalf-III, loaded from the one parameter file config/robot.yaml.

Pure Python (no rclpy). Frames, leg order and joint names: docs/conventions.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from scalf_description.config_loader import read_params_file

LEG_NAMES: tuple[str, ...] = ("rf", "lf", "rh", "lh")  # paper §2.1: i = 0..3
JOINT_NAMES_PER_LEG: tuple[str, ...] = ("hip_roll", "hip_pitch", "knee")
JOINT_NAMES: tuple[str, ...] = tuple(
    f"{leg}_{joint}" for leg in LEG_NAMES for joint in JOINT_NAMES_PER_LEG
)
G1: tuple[int, int] = (1, 2)  # {LF, RH}, paper §2.2.1
G2: tuple[int, int] = (0, 3)  # {RF, LH}
NUM_LEGS = 4
NUM_JOINTS = 12
LINK_NAMES: tuple[str, ...] = ("hip", "thigh", "shank")
# Lateral side of each leg: -1 right (RF, RH), +1 left (LF, LH).
SIDE_SIGN: tuple[float, ...] = (-1.0, 1.0, -1.0, 1.0)

_PACKAGE = "scalf_description"


def _frozen(a: Any, shape: tuple[int, ...] | None = None) -> np.ndarray:
    arr = np.array(a, dtype=float)
    if shape is not None and arr.shape != shape:
        raise ValueError(f"expected shape {shape}, got {arr.shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class RobotParams:
    """All robot constants. Arrays are read-only numpy arrays; per-joint arrays are (12,),
    leg-major in JOINT_NAMES order; per-leg arrays are (4, ...) in LEG_NAMES order."""

    name: str
    gravity: float                 # |g| [m/s^2]
    torso_mass: float              # m_B without legs [kg]
    torso_inertia: np.ndarray      # (3,) diagonal about B [kg m^2]
    torso_size: np.ndarray         # (3,) box length, width, height [m]
    link_masses: np.ndarray        # (3,) hip, thigh, shank [kg]
    link_coms: np.ndarray          # (3, 3) COM in link frame, y outward [m]
    link_inertias: np.ndarray      # (3, 3) diagonal inertia about COM [kg m^2]
    hip_positions: np.ndarray      # (4, 3) origins of {O_i} in the body frame [m]
    l0: float                      # L0 [m], paper §2.1
    l1: float                      # L1 [m]
    l2: float                      # L2 [m]
    knee_sign: np.ndarray          # (4,) +-1, sign of the knee angle (IK branch)
    joint_lower: np.ndarray        # (12,) [rad]
    joint_upper: np.ndarray        # (12,) [rad]
    torque_limits: np.ndarray      # (12,) symmetric |tau| limit [N m]
    joint_damping: np.ndarray      # (12,) [N m s/rad]
    joint_armature: np.ndarray     # (12,) [kg m^2]
    foot_radius: float             # [m]
    friction: float                # Coulomb mu, foot on ground
    stand_height: float            # H_s [m], Table 1
    leg_stand_z: float             # L_s [m], Table 1
    crouch_leg_z: float            # foot z in {O_i} at the crouched spawn [m]
    home_q: np.ndarray             # (12,) stand pose [rad]
    source: Path | None = field(default=None)

    @property
    def leg_mass(self) -> float:
        """Mass of one leg [kg]."""
        return float(np.sum(self.link_masses))

    @property
    def total_mass(self) -> float:
        """Torso plus four legs [kg]."""
        return self.torso_mass + NUM_LEGS * self.leg_mass

    @property
    def side_sign(self) -> np.ndarray:
        """(4,) -1 for right legs, +1 for left legs."""
        return np.array(SIDE_SIGN)

    @property
    def stand_foot_positions(self) -> np.ndarray:
        """(4, 3) stand foot positions in the leg frames: (0, +-L0, L_s)."""
        p = np.zeros((NUM_LEGS, 3))
        p[:, 1] = self.side_sign * self.l0
        p[:, 2] = self.leg_stand_z
        return p


def package_config(package: str, filename: str, module_file: str) -> Path:
    """share/<package>/config/<filename> if ament_index_python finds it installed, else the
    source tree's config/<filename> next to the package of `module_file` (its __file__).
    Every package's default config path comes from here."""
    try:
        from ament_index_python.packages import (  # type: ignore[import-not-found]
            get_package_share_directory,
        )

        try:
            p = Path(get_package_share_directory(package)) / "config" / filename
            if p.is_file():
                return p
        except Exception:  # noqa: BLE001 - not installed: fall back to the source tree
            pass
    except ImportError:
        pass
    return Path(module_file).resolve().parents[1] / "config" / filename


def joint_order(names: Sequence[str]) -> np.ndarray:
    """Indices that put a JointState's arrays in JOINT_NAMES order (ValueError if one of the
    12 joints is missing)."""
    names = list(names)
    missing = [j for j in JOINT_NAMES if j not in names]
    if missing:
        raise ValueError(f"joints missing: {missing} (need all of {list(JOINT_NAMES)})")
    return np.array([names.index(j) for j in JOINT_NAMES])


def default_robot_yaml() -> Path:
    """The installed share/scalf_description/config/robot.yaml, else the source tree's."""
    return package_config(_PACKAGE, "robot.yaml", __file__)


class _Reader:
    """Key access with error messages naming the file and the dotted key."""

    def __init__(self, d: Mapping[str, Any], where: str) -> None:
        self.d = d
        self.where = where

    def get(self, key: str) -> Any:
        node: Any = self.d
        parts = key.split(".")
        for i, part in enumerate(parts):
            if not isinstance(node, Mapping) or part not in node:
                raise ValueError(
                    f"{self.where}: missing key 'robot.{'.'.join(parts[: i + 1])}'"
                )
            node = node[part]
        return node

    def num(self, key: str) -> float:
        v = self.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{self.where}: 'robot.{key}' must be a finite number, got {v!r}")
        return float(v)

    def vec(self, key: str, n: int) -> np.ndarray:
        v = self.get(key)
        if (
            not isinstance(v, (list, tuple))
            or len(v) != n
            or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v)
        ):
            raise ValueError(f"{self.where}: 'robot.{key}' must be a list of {n} numbers, "
                             f"got {v!r}")
        arr = np.array(v, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{self.where}: 'robot.{key}' has non-finite values: {v!r}")
        return arr

    def fail(self, key: str, msg: str) -> ValueError:
        return ValueError(f"{self.where}: 'robot.{key}' {msg}")


def robot_params_from_dict(d: Mapping[str, Any], where: str = "<dict>") -> RobotParams:
    """Build RobotParams from the `robot:` mapping (or the whole parameter-file mapping
    `/**: ros__parameters: robot:`). Raises ValueError naming the key on bad input."""
    if not isinstance(d, Mapping):
        raise ValueError(f"{where}: expected a mapping, got {type(d).__name__}")
    if "/**" in d:
        d = d["/**"]
        if not isinstance(d, Mapping) or "ros__parameters" not in d:
            raise ValueError(f"{where}: missing key '/**.ros__parameters'")
        d = d["ros__parameters"]
    if "ros__parameters" in d:
        d = d["ros__parameters"]
    if "robot" in d and isinstance(d["robot"], Mapping):
        d = d["robot"]
    r = _Reader(d, where)

    name = r.get("name")
    if not isinstance(name, str) or not name:
        raise r.fail("name", "must be a non-empty string")
    hips = np.stack([r.vec(f"hip_positions.{leg}", 3) for leg in LEG_NAMES])
    knee_sign = r.vec("knee_sign", 4)
    if not np.all(np.isin(knee_sign, (-1.0, 1.0))):
        raise r.fail("knee_sign", f"entries must be -1 or 1, got {knee_sign.tolist()}")

    lower, upper, tau, damp, arm = (np.zeros(NUM_JOINTS) for _ in range(5))
    for j, jn in enumerate(JOINT_NAMES_PER_LEG):
        lo, hi = r.vec(f"joint_limits.{jn}", 2)
        if not lo < hi:
            raise r.fail(f"joint_limits.{jn}", f"needs lower < upper, got [{lo}, {hi}]")
        if jn == "knee" and lo < 0.0:
            raise r.fail("joint_limits.knee", "is |q| and must be >= 0")
        t = r.num(f"torque_limits.{jn}")
        if t <= 0.0:
            raise r.fail(f"torque_limits.{jn}", f"must be > 0, got {t}")
        dmp = r.num(f"joint_damping.{jn}")
        a = r.num(f"joint_armature.{jn}")
        if dmp < 0.0 or a < 0.0:
            raise r.fail(f"joint_damping/armature.{jn}", "must be >= 0")
        for leg in range(NUM_LEGS):
            k = 3 * leg + j
            if jn == "knee" and knee_sign[leg] < 0:
                lower[k], upper[k] = -hi, -lo
            else:
                lower[k], upper[k] = lo, hi
            tau[k], damp[k], arm[k] = t, dmp, a

    masses, coms, inertias = np.zeros(3), np.zeros((3, 3)), np.zeros((3, 3))
    for i, ln in enumerate(LINK_NAMES):
        masses[i] = r.num(f"leg_links.{ln}.mass")
        coms[i] = r.vec(f"leg_links.{ln}.com", 3)
        inertias[i] = r.vec(f"leg_links.{ln}.inertia", 3)
        if masses[i] <= 0.0 or np.any(inertias[i] <= 0.0):
            raise r.fail(f"leg_links.{ln}", "mass and inertia must be > 0")

    positive = {}
    for key in ("torso.mass", "L0", "L1", "L2", "foot_radius", "friction", "stand_height",
                "gravity"):
        positive[key] = r.num(key)
        if positive[key] <= 0.0:
            raise r.fail(key, f"must be > 0, got {positive[key]}")
    torso_inertia = r.vec("torso.inertia", 3)
    torso_size = r.vec("torso.size", 3)
    if np.any(torso_inertia <= 0.0) or np.any(torso_size <= 0.0):
        raise r.fail("torso", "inertia and size must be > 0")

    v = r.get("home_q")
    if not isinstance(v, (list, tuple)) or len(v) != NUM_JOINTS:
        raise r.fail("home_q", f"must be a list of {NUM_JOINTS} numbers")
    home_q = r.vec("home_q", NUM_JOINTS)

    p = RobotParams(
        name=name,
        gravity=positive["gravity"],
        torso_mass=positive["torso.mass"],
        torso_inertia=_frozen(torso_inertia),
        torso_size=_frozen(torso_size),
        link_masses=_frozen(masses),
        link_coms=_frozen(coms),
        link_inertias=_frozen(inertias),
        hip_positions=_frozen(hips),
        l0=positive["L0"],
        l1=positive["L1"],
        l2=positive["L2"],
        knee_sign=_frozen(knee_sign),
        joint_lower=_frozen(lower),
        joint_upper=_frozen(upper),
        torque_limits=_frozen(tau),
        joint_damping=_frozen(damp),
        joint_armature=_frozen(arm),
        foot_radius=positive["foot_radius"],
        friction=positive["friction"],
        stand_height=positive["stand_height"],
        leg_stand_z=r.num("leg_stand_z"),
        crouch_leg_z=r.num("crouch_leg_z"),
        home_q=_frozen(home_q),
        source=None if where == "<dict>" else Path(where),
    )
    _check_consistency(p, r)
    return p


def _check_consistency(p: RobotParams, r: _Reader) -> None:
    """Cross-checks: hip z vs H_s / L_s, home pose = IK of the stand, limits, mass ratio."""
    from scalf_description.kinematics import LegKinematics  # local: kinematics imports us

    hip_z = p.foot_radius - p.stand_height - p.leg_stand_z
    bad = np.abs(p.hip_positions[:, 2] - hip_z) > 1e-6
    if np.any(bad):
        raise r.fail("hip_positions", f"z must be foot_radius - stand_height - leg_stand_z "
                     f"= {hip_z:.6f} so the torso stands at H_s; got "
                     f"{p.hip_positions[:, 2].tolist()}")
    if p.leg_mass >= p.torso_mass / 15.0:
        raise r.fail("leg_links", f"leg mass {p.leg_mass} kg must be < torso/15 "
                     "(paper §2.3.1)")
    kin = LegKinematics(p)
    for leg in range(NUM_LEGS):
        try:
            q = kin.ik(leg, p.stand_foot_positions[leg])
        except ValueError as e:
            raise r.fail("leg_stand_z", f"stand foot out of reach: {e}") from e
        got = p.home_q[3 * leg:3 * leg + 3]
        if np.max(np.abs(q - got)) > 1e-6:
            raise r.fail("home_q", f"leg {LEG_NAMES[leg]} is {got.tolist()}, but the IK of "
                         f"the stand foot is {q.tolist()}")
    outside = (p.home_q < p.joint_lower) | (p.home_q > p.joint_upper)
    if np.any(outside):
        names = [JOINT_NAMES[k] for k in np.flatnonzero(outside)]
        raise r.fail("home_q", f"outside joint_limits for {names}")


def load_robot_params(path: str | Path | None = None) -> RobotParams:
    """Load RobotParams from a robot.yaml (default: default_robot_yaml()).

    Raises FileNotFoundError if the file is missing, ValueError (naming the file and key)
    if it is malformed."""
    p, data = read_params_file(path, default_robot_yaml, "robot parameter file")
    try:
        robot = data["/**"]["ros__parameters"]["robot"]
    except (KeyError, TypeError):
        raise ValueError(f"{p}: missing key '/**.ros__parameters.robot'") from None
    return robot_params_from_dict(robot, where=str(p))
