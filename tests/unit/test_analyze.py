"""Bag analysis (`scalf_tools.evaluation`) on synthetic bags with known answers.

The main bag is written with rosbags' own Writer (MCAP storage), so the analysis is checked
against bags from another writer than ours; the latency bag is written with our BagWriter,
which stores publication wall times.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from harness import ROOT
from scalf_tools.evaluation.analyze import analyze
from scalf_tools.evaluation.criteria import flight_mask, intervals
from scalf_tools.bag import BagWriter, make_qos
from scalf_tools.bag.typesupport import TypeRegistry, share_dirs

DT_NS = 5_000_000                 # 200 Hz
N = 1201                          # ticks 0..1200: 0 .. 6 s
V_ACTUAL = 0.45                   # [m/s] while 0.5 m/s is commanded (1 s <= t < 4 s)
FLIGHTS = (2.5, 3.0, 3.5)         # starts of the three 50 ms flight phases [s]
EST_OFFSET = np.array([0.01, -0.02, 0.005])


def _registry() -> TypeRegistry:
    # The source tree first: scalf_msgs/msg/*.msg are found without a build.
    return TypeRegistry(dirs=[ROOT / "src", *share_dirs()])


class _Msgs:
    """Builds rosbags message objects of a typestore."""

    def __init__(self, reg: TypeRegistry) -> None:
        for t in ("nav_msgs/msg/Odometry", "geometry_msgs/msg/Twist",
                  "scalf_msgs/msg/FootContacts", "scalf_msgs/msg/ForceDistribution",
                  "sensor_msgs/msg/JointState", "sensor_msgs/msg/Imu",
                  "rosgraph_msgs/msg/Clock"):
            reg.ensure(t)
        self.store = reg.store
        self.T = reg.store.types

    def time(self, ns: int):
        return self.T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000,
                                                      nanosec=ns % 1_000_000_000)

    def header(self, ns: int, frame: str = "odom"):
        return self.T["std_msgs/msg/Header"](stamp=self.time(ns), frame_id=frame)

    def vec(self, x=0.0, y=0.0, z=0.0):
        return self.T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))

    def odom(self, ns: int, pos, quat_xyzw, v_body):
        T = self.T
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=float(pos[0]), y=float(pos[1]),
                                                  z=float(pos[2])),
            orientation=T["geometry_msgs/msg/Quaternion"](
                x=float(quat_xyzw[0]), y=float(quat_xyzw[1]), z=float(quat_xyzw[2]),
                w=float(quat_xyzw[3])))
        twist = T["geometry_msgs/msg/Twist"](linear=self.vec(*v_body), angular=self.vec())
        return T["nav_msgs/msg/Odometry"](
            header=self.header(ns), child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose,
                                                           covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist,
                                                             covariance=np.zeros(36)))

    def cdr(self, msg, msgtype: str) -> bytes:
        return bytes(self.store.serialize_cdr(msg, msgtype))


def _truth(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ground-truth position, quaternion (x, y, z, w) and body velocity at tick k."""
    t = k * DT_NS * 1e-9
    x = V_ACTUAL * (min(max(t, 1.0), 4.0) - 1.0)
    vx = V_ACTUAL if 1.0 <= t < 4.0 - 1e-12 else 0.0
    z = 0.3 if t >= 5.5 - 1e-12 else 0.8
    roll = math.radians(2.0) * math.sin(2 * math.pi * t)
    pitch = math.radians(50.0) if 2.0 - 1e-12 <= t < 2.1 - 1e-12 else 0.0
    r = Rotation.from_euler("xyz", [roll, pitch, 0.0])
    return np.array([x, 0.0, z]), r.as_quat(), r.inv().apply([vx, 0.0, 0.0])


def _is_flight(k: int) -> bool:
    t = k * DT_NS * 1e-9
    return any(s - 1e-9 <= t < s + 0.05 - 1e-9 for s in FLIGHTS)


def write_synthetic(path: Path, use_rosbags: bool = True, chunk_size: int = 1 << 20) -> Path:
    """The synthetic run (see the module constants) as a bag."""
    reg = _registry()
    m = _Msgs(reg)
    rows: list[tuple[str, str, int, bytes]] = []   # topic, type, log_time, cdr
    for k in range(N):
        ns = k * DT_NS
        pos, q, v = _truth(k)
        gt = m.cdr(m.odom(ns, pos, q, v), "nav_msgs/msg/Odometry")
        for _ in range(3 if k == 0 else 1):        # the sim re-sends tick 0
            rows.append(("/ground_truth/odom", "nav_msgs/msg/Odometry", ns, gt))
        if ns >= 500_000_000:                      # the estimator is ready from 0.5 s
            rows.append(("/odom", "nav_msgs/msg/Odometry", ns, m.cdr(
                m.odom(ns, pos + EST_OFFSET, q, v + [0.02, 0.0, 0.0]),
                "nav_msgs/msg/Odometry")))
        t = ns * 1e-9
        fz = [0.0] * 4 if _is_flight(k) else [735.0] * 4
        if 1.5 <= t < 1.55:
            fz = [0.0, 0.0, 0.0, 735.0]            # three unloaded feet: not a flight
        rows.append(("/foot_contacts", "scalf_msgs/msg/FootContacts", ns, m.cdr(
            m.T["scalf_msgs/msg/FootContacts"](header=m.header(ns),
                                               contact=np.array([f > 0 for f in fz]),
                                               force=[m.vec(0, 0, f) for f in fz]),
            "scalf_msgs/msg/FootContacts")))
        fly = _is_flight(k)
        T = m.T
        rows.append(("/force_distribution", "scalf_msgs/msg/ForceDistribution", ns, m.cdr(
            T["scalf_msgs/msg/ForceDistribution"](
                header=m.header(ns), status=2 if fly else 0, num_stance=0 if fly else 4,
                solve_time=999e-6 if fly else (20 + k % 10) * 1e-6, iterations=3,
                fallback_count=0, desired_wrench=T["geometry_msgs/msg/Wrench"](
                    force=m.vec(), torque=m.vec()),
                desired_force=[m.vec() for _ in range(4)], residual_force=0.0,
                residual_torque=0.0), "scalf_msgs/msg/ForceDistribution")))
    for t, vx in ((1.0, 0.5), (4.0, 0.0)):
        rows.append(("/cmd_vel", "geometry_msgs/msg/Twist", int(t * 1e9), m.cdr(
            m.T["geometry_msgs/msg/Twist"](linear=m.vec(vx), angular=m.vec()),
            "geometry_msgs/msg/Twist")))
    rows.sort(key=lambda r: r[2])
    types = {r[0]: r[1] for r in rows}
    if use_rosbags:
        from rosbags.rosbag2 import StoragePlugin, Writer

        with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            conns = {topic: w.add_connection(topic, typ, typestore=reg.store)
                     for topic, typ in types.items()}
            for topic, _, ns, data in rows:
                w.write(conns[topic], ns, data)
    else:
        w = BagWriter(path, chunk_size=chunk_size)
        for topic, typ in types.items():
            w.add_topic(topic, typ, *reg.definition(typ), [make_qos()])
        for topic, _, ns, data in rows:
            w.write(topic, ns, data, publish_time=1_700_000_000_000_000_000 + ns)
        w.close()
    return path


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> dict:
    tmp = tmp_path_factory.mktemp("analyze")
    return analyze(write_synthetic(tmp / "bag"), tmp / "out", quiet=True)


def test_distance_segments_and_tracking(report: dict) -> None:
    """Path length, per-segment speeds and tracking error of the known run."""
    m = report["metrics"]
    assert m["distance"]["source"] == "/ground_truth/odom"
    assert m["distance"]["path_length_m"] == pytest.approx(3 * V_ACTUAL, abs=1e-9)
    assert m["distance"]["net_displacement_m"] == pytest.approx(3 * V_ACTUAL, abs=1e-9)
    segs = m["segments"]["segments"]
    assert [(s["t_start"], s["command"]["vx"]) for s in segs] == [
        (0.0, 0.0), (1.0, 0.5), (4.0, 0.0)]
    assert [s["mean_vx_mps"] for s in segs] == pytest.approx([0.0, V_ACTUAL, 0.0], abs=1e-9)
    assert segs[1]["mean_speed_mps"] == pytest.approx(V_ACTUAL, abs=1e-9)
    track = m["velocity_tracking"]["/cmd_vel"]
    n_cmd = 600                                    # ticks with 1 s <= t < 4 s
    assert track["vx"]["n"] == N                   # tick 0's re-sends count once
    assert track["vx"]["rms"] == pytest.approx(0.05 * math.sqrt(n_cmd / N), rel=1e-9)
    assert track["vx"]["max_abs"] == pytest.approx(0.05, abs=1e-9)
    assert track["vy"]["max_abs"] == pytest.approx(0.0, abs=1e-9)


def test_attitude_falls_and_flight(report: dict) -> None:
    """Roll/pitch/height statistics; two falls (tilt, height); three 50 ms flights."""
    m = report["metrics"]
    assert m["attitude"]["roll_deg"]["max_abs"] == pytest.approx(2.0, abs=1e-3)
    assert m["attitude"]["pitch_deg"]["max"] == pytest.approx(50.0, abs=1e-9)
    assert m["attitude"]["height_m"]["min"] == pytest.approx(0.3)
    falls = m["falls"]
    assert falls["count"] == 2
    tilt, low = falls["events"]
    assert (tilt["t_start"], tilt["t_end"]) == pytest.approx((2.0, 2.095))
    assert "roll" in tilt["reason"] and "height" not in tilt["reason"]
    assert low["t_start"] == pytest.approx(5.5) and low["t_end"] == pytest.approx(6.0)
    assert low["reason"] == "height < 0.45 m"
    fl = m["flight_phases"]
    assert fl["count"] == 3, "three feet unloaded is not a flight"
    assert [p["t_start"] for p in fl["phases"]] == pytest.approx(list(FLIGHTS))
    assert fl["durations_s"]["min"] == pytest.approx(0.05)
    assert fl["durations_s"]["max"] == pytest.approx(0.05)
    assert fl["total_s"] == pytest.approx(0.15)


def test_estimator_qp_and_latency(report: dict) -> None:
    """Estimator error at matched stamps; QP stats of the ticks that ran it; latency is
    null with a reason in a bag without publication wall times (rosbags' writer)."""
    m = report["metrics"]
    e = m["estimator_error"]
    assert e["matched"] == N - 100                 # /odom from 0.5 s
    for i, a in enumerate("xyz"):
        assert e["position_m"][a]["mean"] == pytest.approx(EST_OFFSET[i], abs=1e-12)
        assert e["position_m"][a]["std"] == pytest.approx(0.0, abs=1e-12)
    assert e["velocity_body_mps"]["x"]["mean"] == pytest.approx(0.02, abs=1e-12)
    assert e["attitude_deg"]["roll"]["max_abs"] == pytest.approx(0.0, abs=1e-9)
    assert e["horizontal_error_final_m"] == pytest.approx(math.hypot(0.01, 0.02))
    qp = m["qp_solve_time"]
    assert qp["status_counts"] == {"solved": N - 30, "fallback": 0, "no_stance": 30}
    assert qp["solve_time_us"]["n"] == N - 30
    assert qp["solve_time_us"]["median"] == pytest.approx(24.5, abs=0.6)
    assert qp["solve_time_us"]["max"] == pytest.approx(29.0)
    assert m["control_loop_latency"] is None
    assert "no /joint_states" in report["null_reasons"]["control_loop_latency"]


def test_plots_are_written(report: dict) -> None:
    """Every plot exists as a PNG; metrics.json is valid JSON with the same content."""
    for name, path in report["plots"].items():
        assert path is not None, (name, report["plot_null_reasons"])
        assert Path(path).read_bytes()[:4] == b"\x89PNG", name
    on_disk = json.loads((Path(report["out_dir"]) / "metrics.json").read_text())
    assert on_disk["metrics"]["flight_phases"]["count"] == 3


def test_latency_from_publication_times(tmp_path: Path) -> None:
    """Wall-clock latencies from MCAP publish_time (our writer stores it)."""
    reg = _registry()
    m = _Msgs(reg)
    w = BagWriter(tmp_path / "lat")
    for topic, typ in (("/clock", "rosgraph_msgs/msg/Clock"),
                       ("/joint_states", "sensor_msgs/msg/JointState"),
                       ("/odom", "nav_msgs/msg/Odometry"),
                       ("/joint_commands", "sensor_msgs/msg/JointState")):
        w.add_topic(topic, typ, *reg.definition(typ), [make_qos()])
    wall0 = 1_700_000_000_000_000_000
    for k in range(200):
        ns = k * DT_NS                             # 5 ms of sim time per tick ...
        pub = wall0 + k * 4_000_000                # ... in 4 ms of wall time
        copies = 3 if k == 1 else 1                # a re-sent tick: its latency is unknown
        for c in range(copies):
            w.write("/clock", ns, m.cdr(m.T["rosgraph_msgs/msg/Clock"](clock=m.time(ns)),
                                        "rosgraph_msgs/msg/Clock"), pub - 100_000 + c)
            js = m.T["sensor_msgs/msg/JointState"](header=m.header(ns), name=[],
                                                   position=np.zeros(0),
                                                   velocity=np.zeros(0), effort=np.zeros(0))
            w.write("/joint_states", ns, m.cdr(js, "sensor_msgs/msg/JointState"), pub + c)
        w.write("/odom", ns, m.cdr(m.odom(ns, [0, 0, 0.8], [0, 0, 0, 1], [0, 0, 0]),
                                   "nav_msgs/msg/Odometry"), pub + 1_000_000)
        w.write("/joint_commands", ns, m.cdr(js, "sensor_msgs/msg/JointState"),
                pub + (500_000_000 if k == 0 else 2_500_000))  # the sim waits at tick 0
    w.close()
    rep = analyze(tmp_path / "lat", tmp_path / "out", plots=False, quiet=True)
    lat = rep["metrics"]["control_loop_latency"]
    assert lat["joint_states_to_odom_ms"]["median"] == pytest.approx(1.0)
    assert lat["odom_to_joint_commands_ms"]["median"] == pytest.approx(1.5)
    assert lat["joint_states_to_joint_commands_ms"]["n"] == 198, "ticks 0 and 1 skipped"
    assert lat["joint_states_to_joint_commands_ms"]["max"] == pytest.approx(2.5)
    assert lat["joint_commands_to_next_joint_states_ms"]["median"] == pytest.approx(1.5)
    assert lat["tick_wall_period_ms"]["median"] == pytest.approx(4.0)
    assert lat["real_time_factor"] == pytest.approx(1.25)


def test_missing_topics_give_null_with_reasons(tmp_path: Path) -> None:
    """A bag with only /imu: every metric and plot is null with a reason; no crash."""
    reg = _registry()
    m = _Msgs(reg)
    w = BagWriter(tmp_path / "imu")
    w.add_topic("/imu", "sensor_msgs/msg/Imu", *reg.definition("sensor_msgs/msg/Imu"), [])
    imu = m.T["sensor_msgs/msg/Imu"](
        header=m.header(0), orientation=m.T["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=0.0, w=1.0), orientation_covariance=np.zeros(9),
        angular_velocity=m.vec(), angular_velocity_covariance=np.zeros(9),
        linear_acceleration=m.vec(0, 0, 9.81), linear_acceleration_covariance=np.zeros(9))
    w.write("/imu", 0, m.cdr(imu, "sensor_msgs/msg/Imu"))
    w.close()
    rep = analyze(tmp_path / "imu", tmp_path / "out", quiet=True)
    assert all(v is None for v in rep["metrics"].values()), rep["metrics"]
    assert set(rep["null_reasons"]) == set(rep["metrics"])
    assert not any(r.startswith("failed") for r in rep["null_reasons"].values())
    assert "no pose" in rep["null_reasons"]["distance"]
    assert "/foot_contacts" in rep["null_reasons"]["flight_phases"]
    assert all(p is None for p in rep["plots"].values())
    assert not any(r.startswith("failed") for r in rep["plot_null_reasons"].values())


def test_truncated_bag_is_analysed_as_far_as_intact(tmp_path: Path) -> None:
    """Cut the .mcap in half: the report says the bag was salvaged and why, and the metrics
    cover the intact first part."""
    bag = write_synthetic(tmp_path / "bag", use_rosbags=False, chunk_size=16384)
    mcap = next(bag.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    rep = analyze(bag, tmp_path / "out", plots=False, quiet=True)
    assert rep["bag"]["salvaged"]
    assert "rosbags cannot open" in rep["bag"]["problems"][0]
    assert any("truncated at byte" in p for p in rep["bag"]["problems"])
    end = rep["bag"]["end_s"]
    assert 2.0 < end < 4.5
    dist = rep["metrics"]["distance"]
    assert dist["path_length_m"] == pytest.approx(V_ACTUAL * (min(end, 4.0) - 1.0), abs=0.01)


def test_interval_helpers() -> None:
    """Runs of True, and the all-four-below-threshold flight mask."""
    assert intervals(np.array([0, 1, 1, 0, 1], bool)) == [(1, 2), (4, 4)]
    assert intervals(np.zeros(0, bool)) == []
    fz = np.array([[0, 0, 0, 0], [10, 0, 0, 0], [40, 0, 0, 0]], float)
    assert flight_mask(fz, 30.0).tolist() == [True, True, False]
