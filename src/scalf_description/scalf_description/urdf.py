"""The kinematic tree of SCalf-III from RobotParams: its URDF and its frame transforms.

Pure Python (no rclpy). One tree model (`RobotTree`, built by `robot_tree`) gives both the
URDF (`urdf_xml`) and the parent -> child transform of every joint for a joint vector
(`RobotTree.joint_transforms`, `RobotTree.fixed_transforms`); the MJCF (scalf_sim.mjcf)
takes its leg body offsets and sensor sites from it too.

Links (MuJoCo body or site in brackets): base_link (body torso), <leg>_hip_link,
<leg>_thigh_link, <leg>_shank_link (bodies <leg>_hip|thigh|shank), <leg>_foot (site
<leg>_foot: the foot sphere centre, the point of kinematics.py), imu_link (site imu),
range_link (site range). Joints: JOINT_NAMES (revolute) and the fixed <leg>_foot_joint,
imu_joint, range_joint.

range_link follows sensor_msgs/Range (the beam along its x axis), so it is the MuJoCo
range site (beam along the site's z axis) rotated by -90 deg about the site's y axis:
x_link = z_site, z_link = -x_site. Quaternions are (w, x, y, z) (docs/conventions.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from scalf_description.params import (
    JOINT_NAMES_PER_LEG,
    LEG_NAMES,
    NUM_JOINTS,
    RobotParams,
)

BASE_LINK = "base_link"
IMU_LINK = "imu_link"
RANGE_LINK = "range_link"
RANGE_PITCH_DEG = 30.0     # chosen: the terrain rangefinder looks 30 deg below the body x axis
RANGE_FACE_OFFSET = 0.005  # chosen: the rangefinder sits 5 mm in front of the torso face [m]
# URDF materials: the MJCF's colours (visual class, shank and collision, foot)
MATERIALS: dict[str, tuple[float, float, float, float]] = {
    "orange": (0.85, 0.45, 0.1, 1.0), "grey": (0.3, 0.3, 0.3, 1.0),
    "black": (0.1, 0.1, 0.1, 1.0)}

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


def link_name(leg: str, part: str) -> str:
    """URDF link of a leg part: 'hip', 'thigh', 'shank' -> '<leg>_<part>_link'; 'foot' ->
    '<leg>_foot'."""
    return f"{leg}_foot" if part == "foot" else f"{leg}_{part}_link"


# ---------------------------------------------------------------------------- model
@dataclass(frozen=True)
class Inertial:
    """Mass [kg], COM in the link frame [m], diagonal inertia about the COM [kg m^2]."""

    mass: float
    com: Vec3
    inertia: Vec3


@dataclass(frozen=True)
class Shape:
    """A visual or collision primitive. size: box (x, y, z) full lengths; cylinder
    (radius, length) along its z axis; sphere (radius,). Pose in the link frame; material:
    a key of MATERIALS."""

    kind: str
    size: tuple[float, ...]
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)
    material: str = "orange"


@dataclass(frozen=True)
class Link:
    """A link; a frame without mass (foot, sensors) has inertial None."""

    name: str
    inertial: Inertial | None = None
    visuals: tuple[Shape, ...] = ()
    collisions: tuple[Shape, ...] = ()


@dataclass(frozen=True)
class Joint:
    """A revolute or fixed joint: the child frame is at `xyz`, rotated by `rpy` (URDF: fixed
    axes, R = Rz(yaw) Ry(pitch) Rx(roll)), in the parent frame, then by q about `axis`."""

    name: str
    kind: str
    parent: str
    child: str
    xyz: Vec3
    rpy: Vec3 = (0.0, 0.0, 0.0)
    axis: Vec3 = (0.0, 0.0, 0.0)
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 0.0
    damping: float = 0.0

    @property
    def origin_quat(self) -> Quat:
        """Rotation of the joint origin, (w, x, y, z)."""
        return rpy_to_quat(self.rpy)


@dataclass(frozen=True)
class FrameTransform:
    """Pose of frame `child` in frame `parent`: translation [m], rotation (w, x, y, z)."""

    parent: str
    child: str
    translation: Vec3
    quat_wxyz: Quat


@dataclass(frozen=True)
class RobotTree:
    """Links and joints of the robot; revolute joints in JOINT_NAMES order, then the fixed
    ones."""

    name: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]

    @property
    def base_link(self) -> str:
        """The root link (the torso)."""
        return self.links[0].name

    @property
    def movable(self) -> tuple[Joint, ...]:
        """The revolute joints, JOINT_NAMES order."""
        return tuple(j for j in self.joints if j.kind == "revolute")

    @property
    def fixed(self) -> tuple[Joint, ...]:
        """The fixed joints (feet, imu_link, range_link)."""
        return tuple(j for j in self.joints if j.kind == "fixed")

    def joint(self, name: str) -> Joint:
        """The joint called `name` (KeyError naming it if there is none)."""
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(f"robot tree has no joint {name!r}")

    def joint_transforms(self, q: Sequence[float]) -> list[FrameTransform]:
        """Parent -> child transform of every revolute joint at q (12 angles, JOINT_NAMES
        order). ValueError if q is not 12 finite numbers."""
        qa = np.asarray(q, dtype=float)
        if qa.shape != (NUM_JOINTS,) or not np.all(np.isfinite(qa)):
            raise ValueError(f"joint vector must be {NUM_JOINTS} finite numbers in JOINT_NAMES "
                             f"order, got {np.asarray(q).tolist()}")
        return [_transform(j, float(v)) for j, v in zip(self.movable, qa)]

    def fixed_transforms(self) -> list[FrameTransform]:
        """Parent -> child transform of every fixed joint."""
        return [_transform(j, 0.0) for j in self.fixed]

    def link_poses(self, q: Sequence[float]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every link's pose in base_link at q: {link: (rotation 3x3, translation 3)}, the
        composition of joint_transforms and fixed_transforms."""
        poses = {self.base_link: (np.eye(3), np.zeros(3))}
        edges = {t.child: t for t in self.joint_transforms(q) + self.fixed_transforms()}
        for j in self.joints:  # parents come before their children
            t = edges[j.child]
            r0, p0 = poses[t.parent]
            poses[t.child] = (r0 @ quat_to_matrix(t.quat_wxyz),
                              p0 + r0 @ np.asarray(t.translation))
        return poses


def _transform(j: Joint, q: float) -> FrameTransform:
    rot = j.origin_quat
    if j.kind == "revolute":
        s = math.sin(0.5 * q)
        rot = quat_mul(rot, (math.cos(0.5 * q), s * j.axis[0], s * j.axis[1], s * j.axis[2]))
    return FrameTransform(j.parent, j.child, j.xyz, rot)


# ---------------------------------------------------------------------------- rotations
def quat_mul(a: Quat, b: Quat) -> Quat:
    """Hamilton product a * b of (w, x, y, z) quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def rpy_to_quat(rpy: Vec3) -> Quat:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) as (w, x, y, z)."""
    r, p, y = (0.5 * float(v) for v in rpy)
    qx = (math.cos(r), math.sin(r), 0.0, 0.0)
    qy = (math.cos(p), 0.0, math.sin(p), 0.0)
    qz = (math.cos(y), 0.0, 0.0, math.sin(y))
    return quat_mul(qz, quat_mul(qy, qx))


def quat_to_matrix(q: Quat) -> np.ndarray:
    """Rotation matrix of a unit (w, x, y, z) quaternion."""
    w, x, y, z = q
    return np.array((
        (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)),
        (2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)),
        (2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)),
    ))


# ---------------------------------------------------------------------------- building
def robot_tree(robot: RobotParams, base_link: str = BASE_LINK) -> RobotTree:
    """The kinematic tree of `robot`, the same bodies, joints, inertials and geoms as the
    MJCF. base_link: name of the root (torso) link."""
    p = robot
    size = tuple(float(v) for v in p.torso_size)
    links = [Link(base_link,
                  Inertial(p.torso_mass, (0.0, 0.0, 0.0), _vec(p.torso_inertia)),
                  visuals=(Shape("box", size),),
                  collisions=(Shape("box", size, material="grey"),))]
    joints: list[Joint] = []
    fixed: list[Joint] = []
    extra_links: list[Link] = []
    half_pi = 0.5 * math.pi
    for i, leg in enumerate(LEG_NAMES):
        s = float(p.side_sign[i])
        hip, thigh, shank, foot = (link_name(leg, n) for n in ("hip", "thigh", "shank", "foot"))
        offsets = {
            "hip_roll": (base_link, hip, _vec(p.hip_positions[i]), (1.0, 0.0, 0.0)),
            "hip_pitch": (hip, thigh, (0.0, s * p.l0, 0.0), (0.0, 1.0, 0.0)),
            "knee": (thigh, shank, (0.0, 0.0, -p.l1), (0.0, 1.0, 0.0)),
        }
        for j, jn in enumerate(JOINT_NAMES_PER_LEG):
            parent, child, xyz, axis = offsets[jn]
            k = 3 * i + j
            joints.append(Joint(f"{leg}_{jn}", "revolute", parent, child, xyz, axis=axis,
                                lower=float(p.joint_lower[k]), upper=float(p.joint_upper[k]),
                                effort=float(p.torque_limits[k]),
                                damping=float(p.joint_damping[k])))
        coms = [_vec(np.asarray(p.link_coms[n]) * (1.0, s, 1.0)) for n in range(3)]
        inert = [Inertial(float(p.link_masses[n]), coms[n], _vec(p.link_inertias[n]))
                 for n in range(3)]
        links += [
            Link(hip, inert[0], visuals=(
                Shape("cylinder", (0.06, 0.16), rpy=(0.0, half_pi, 0.0)),
                Shape("cylinder", (0.03, p.l0), xyz=(0.0, 0.5 * s * p.l0, 0.0),
                      rpy=(half_pi, 0.0, 0.0)))),
            Link(thigh, inert[1], visuals=(
                Shape("cylinder", (0.05, p.l1), xyz=(0.0, 0.0, -0.5 * p.l1)),)),
            Link(shank, inert[2], visuals=(
                Shape("cylinder", (0.035, p.l2), xyz=(0.0, 0.0, -0.5 * p.l2),
                      material="grey"),)),
        ]
        ball = Shape("sphere", (p.foot_radius,), material="black")
        extra_links.append(Link(foot, visuals=(ball,), collisions=(ball,)))
        fixed.append(Joint(f"{leg}_foot_joint", "fixed", shank, foot, (0.0, 0.0, -p.l2)))
    fixed.append(Joint("imu_joint", "fixed", base_link, IMU_LINK, (0.0, 0.0, 0.0)))
    fixed.append(Joint("range_joint", "fixed", base_link, RANGE_LINK,
                       (0.5 * size[0] + RANGE_FACE_OFFSET, 0.0, 0.0),
                       rpy=(0.0, math.radians(RANGE_PITCH_DEG), 0.0)))
    extra_links += [Link(IMU_LINK), Link(RANGE_LINK)]
    return RobotTree(p.name, tuple(links + extra_links), tuple(joints + fixed))


def _vec(a: Sequence[float]) -> Vec3:
    x, y, z = (float(v) for v in a)
    return (x, y, z)


# ---------------------------------------------------------------------------- URDF
def _f(*vals: float) -> str:
    """Numbers for XML: shortest round-trip repr, '-0' normalised."""
    out = []
    for v in vals:
        v = float(v)
        s = repr(0.0 if v == 0.0 else v)
        out.append(s[:-2] if s.endswith(".0") else s)
    return " ".join(out)


def _shape_xml(tag: str, sh: Shape, color: bool) -> list[str]:
    if sh.kind == "box":
        geom = f'<box size="{_f(*sh.size)}"/>'
    elif sh.kind == "cylinder":
        geom = f'<cylinder radius="{_f(sh.size[0])}" length="{_f(sh.size[1])}"/>'
    elif sh.kind == "sphere":
        geom = f'<sphere radius="{_f(sh.size[0])}"/>'
    else:
        raise ValueError(f"unknown shape kind {sh.kind!r}")
    if sh.material not in MATERIALS:
        raise ValueError(f"unknown material {sh.material!r}; known: {list(MATERIALS)}")
    out = [f"    <{tag}>",
           f'      <origin xyz="{_f(*sh.xyz)}" rpy="{_f(*sh.rpy)}"/>',
           f"      <geometry>{geom}</geometry>"]
    if color:
        out.append(f'      <material name="{sh.material}"/>')
    return out + [f"    </{tag}>"]


def urdf_xml(robot: RobotParams | RobotTree, base_link: str = BASE_LINK) -> str:
    """URDF of the robot (a RobotParams, or a tree from robot_tree)."""
    tree = robot if isinstance(robot, RobotTree) else robot_tree(robot, base_link)
    lines = ['<?xml version="1.0"?>',
             "<!-- Generated by scalf_description.urdf from config/robot.yaml. The joint "
             "velocity limit 0 means: none given (robot.yaml has none). -->",
             f'<robot name="{tree.name}">']
    for name, rgba in MATERIALS.items():
        lines.append(f'  <material name="{name}"><color rgba="{_f(*rgba)}"/></material>')
    for link in tree.links:
        lines.append(f'  <link name="{link.name}">')
        if link.inertial is not None:
            m = link.inertial
            ixx, iyy, izz = m.inertia
            lines += ["    <inertial>",
                      f'      <origin xyz="{_f(*m.com)}" rpy="0 0 0"/>',
                      f'      <mass value="{_f(m.mass)}"/>',
                      f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" '
                      f'iyz="0" izz="{_f(izz)}"/>',
                      "    </inertial>"]
        for sh in link.visuals:
            lines += _shape_xml("visual", sh, color=True)
        for sh in link.collisions:
            lines += _shape_xml("collision", sh, color=False)
        lines.append("  </link>")
    for j in tree.joints:
        lines += [f'  <joint name="{j.name}" type="{j.kind}">',
                  f'    <parent link="{j.parent}"/>',
                  f'    <child link="{j.child}"/>',
                  f'    <origin xyz="{_f(*j.xyz)}" rpy="{_f(*j.rpy)}"/>']
        if j.kind == "revolute":
            lines += [f'    <axis xyz="{_f(*j.axis)}"/>',
                      f'    <limit lower="{_f(j.lower)}" upper="{_f(j.upper)}" '
                      f'effort="{_f(j.effort)}" velocity="0"/>',
                      f'    <dynamics damping="{_f(j.damping)}" friction="0"/>']
        lines.append("  </joint>")
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
