"""The generated MuJoCo model and worlds."""
import math

import mujoco
import numpy as np
import pytest
from scalf_description.params import JOINT_NAMES, LEG_NAMES, load_robot_params
from scalf_sim import mjcf

KP, KD = 4000.0, 100.0   # joint PD hold [N m/rad], [N m s/rad]


@pytest.fixture(scope="module")
def params():
    return load_robot_params()


def _jid(m, name):
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
    assert i >= 0, name
    return i


def _pd_hold(m, d, params, seconds, release_at=None):
    """PD hold of the home pose at 500 Hz on 1 kHz physics."""
    qa = np.array([m.jnt_qposadr[_jid(m, n)] for n in JOINT_NAMES])
    va = np.array([m.jnt_dofadr[_jid(m, n)] for n in JOINT_NAMES])
    act = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
                    for n in JOINT_NAMES])
    assert np.all(act >= 0)
    n = round(seconds / m.opt.timestep)
    for k in range(n):
        if release_at is not None and abs(d.time - release_at) < 0.5 * m.opt.timestep:
            d.eq_active[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY,
                                          mjcf.PENDULUM_HOLD)] = 0
        if k % 2 == 0:
            tau = KP * (params.home_q - d.qpos[qa]) - KD * d.qvel[va]
            d.ctrl[act] = np.clip(tau, -params.torque_limits, params.torque_limits)
        mujoco.mj_step(m, d)


def _warnings(d):
    return {name: d.warning[int(w)].number for name, w in mujoco.mjtWarning.__members__.items()
            if name != "mjNWARNING" and d.warning[int(w)].number}


@pytest.mark.parametrize("world", mjcf.WORLDS)
def test_every_world_loads_and_steps_without_warnings(params, world):
    m = mjcf.load_model(world, params)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home"))
    # the home keyframe, read through named addresses, is the home pose (and held pendulum)
    np.testing.assert_array_equal([d.qpos[m.jnt_qposadr[_jid(m, n)]] for n in JOINT_NAMES],
                                  params.home_q)
    if world == "pendulum":
        hold = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, mjcf.PENDULUM_HOLD)
        assert d.qpos[m.jnt_qposadr[_jid(m, mjcf.PENDULUM_JOINT)]] == m.eq_data[hold, 0] > 0
    d.qpos[m.jnt_qposadr[_jid(m, mjcf.ROOT_JOINT)] + 2] += 0.02
    _pd_hold(m, d, params, 1.0, release_at=0.1 if world == "pendulum" else None)
    assert d.time == pytest.approx(1.0)
    assert _warnings(d) == {}
    assert np.all(np.isfinite(d.qpos))
    if world == "pendulum":  # released and swung in
        assert abs(d.qpos[m.jnt_qposadr[_jid(m, mjcf.PENDULUM_JOINT)]]) < math.radians(45)


def test_committed_files_are_fresh(params):
    for fname, text in mjcf.generated_files(params).items():
        path = mjcf.MJCF_DIR / fname
        assert path.is_file(), f"{path} missing: run python -m scalf_sim.mjcf --write"
        assert path.read_text() == text, f"{path} stale: run python -m scalf_sim.mjcf --write"
    # the committed scene loads from disk, resolving its <include>
    m = mujoco.MjModel.from_xml_path(str(mjcf.MJCF_DIR / mjcf.SCENE_FILE))
    assert m.nu == 12


def test_model_matches_params(params):
    m = mjcf.load_model("flat", params)
    torso = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, mjcf.TORSO_BODY)
    assert m.body_subtreemass[torso] == pytest.approx(params.total_mass)
    assert m.body_mass[torso] == pytest.approx(params.torso_mass)
    for k, name in enumerate(JOINT_NAMES):
        j = _jid(m, name)
        a = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        assert a >= 0 and m.actuator_trnid[a, 0] == j
        np.testing.assert_allclose(m.actuator_ctrlrange[a],
                                   (-params.torque_limits[k], params.torque_limits[k]))
        assert m.actuator_ctrllimited[a]
        np.testing.assert_allclose(m.jnt_range[j], (params.joint_lower[k],
                                                    params.joint_upper[k]))
        assert m.jnt_limited[j]
        assert m.dof_damping[m.jnt_dofadr[j]] == params.joint_damping[k]
        axis = (1, 0, 0) if name.endswith("hip_roll") else (0, 1, 0)
        np.testing.assert_array_equal(m.jnt_axis[j], axis)
    for leg in LEG_NAMES:
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot")
        assert g >= 0 and m.geom_size[g, 0] == params.foot_radius
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{leg}_foot") >= 0
    for s in ("imu_gyro", "imu_accel", "imu_quat", "terrain_range"):
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, s) >= 0
    # home keyframe, checked through named addresses
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home"))
    q = [d.qpos[m.jnt_qposadr[_jid(m, n)]] for n in JOINT_NAMES]
    np.testing.assert_array_equal(q, params.home_q)


def test_stands_at_stand_height_under_pd_hold(params):
    m = mjcf.load_model("flat", params)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home"))
    root = m.jnt_qposadr[_jid(m, mjcf.ROOT_JOINT)]
    d.qpos[root + 2] += 0.02   # small drop
    _pd_hold(m, d, params, 2.0)
    assert d.qpos[root + 2] == pytest.approx(params.stand_height, abs=0.02)   # H_s
    np.testing.assert_allclose(d.qpos[root + 3:root + 7], (1, 0, 0, 0), atol=1e-3)
    assert np.abs(d.qvel[:6]).max() < 1e-2
    feet = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot") for leg in LEG_NAMES}
    touching = {int(g) for c in d.contact[:d.ncon] for g in c.geom} & feet
    assert touching == feet
    # range sensor: 30 deg below horizontal from the torso front, onto flat ground
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "range")
    r = d.sensordata[m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR,
                                                    "terrain_range")]]
    assert r == pytest.approx(d.site_xpos[site][2] / math.sin(math.radians(30)), rel=1e-3)


def _ground_z(m, x, y):
    """Terrain height below (x, y) by a ray from 5 m down."""
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    geomid = np.zeros(1, dtype=np.int32)
    # exclude the robot: only static geoms (flg_static=1) in group 0 (terrain)
    dist = mujoco.mj_ray(m, d, np.array([x, y, 5.0]), np.array([0.0, 0.0, -1.0]),
                         np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8), 1, -1, geomid)
    return 5.0 - dist


def test_slope_geometry(params):
    th = math.radians(25.0)
    m = mjcf.load_model("slope", params, slope_deg=25.0, run_in=2.0, ramp_length=3.0,
                        top_length=1.5)
    run, rise = 3.0 * math.cos(th), 3.0 * math.sin(th)
    assert _ground_z(m, 1.0, 0.0) == pytest.approx(0.0, abs=1e-9)
    for s in (0.2, 0.5, 0.9):
        x = 2.0 + s * run
        assert _ground_z(m, x, 0.3) == pytest.approx((x - 2.0) * math.tan(th), abs=1e-6)
        x_down = 2.0 + run + 1.5 + s * run
        assert _ground_z(m, x_down, -0.3) == pytest.approx(rise * (1 - s), abs=1e-6)
    assert _ground_z(m, 2.0 + run + 0.75, 0.0) == pytest.approx(rise, abs=1e-9)
    assert _ground_z(m, 2.0 + 2 * run + 1.5 + 1.0, 0.0) == pytest.approx(0.0, abs=1e-9)
    friction = mjcf.load_model("slope", params, friction=0.55)
    g = mujoco.mj_name2id(friction, mujoco.mjtObj.mjOBJ_GEOM, "ramp_up")
    assert friction.geom_friction[g, 0] == 0.55 and friction.geom_priority[g] > 0


def test_a_zero_degree_slope_is_flat_ground(params):
    """slope_deg = 0 (the sim node's declared range starts at 0): flat, no plateau."""
    m = mjcf.load_model("slope", params, slope_deg=0.0, friction=0.6)
    for x in (1.0, 3.5, 6.0, 9.0, 12.0):
        assert _ground_z(m, x, 0.2) == pytest.approx(0.0, abs=1e-9)
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "plateau") == -1
    g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "ramp_up")
    assert m.geom_friction[g, 0] == 0.6
    with pytest.raises(ValueError, match=r"slope_deg must be in \[0, 60\)"):
        mjcf.load_model("slope", params, slope_deg=-1.0)


def test_rough_is_seeded_with_flat_spawn(params):
    a = mjcf.build_world("rough", params, seed=3)
    assert a == mjcf.build_world("rough", params, seed=3)
    assert a != mjcf.build_world("rough", params, seed=4)
    m = mjcf.load_model("rough", params, seed=3, amplitude=0.05)
    assert _ground_z(m, 0.0, 0.0) == pytest.approx(0.0, abs=1e-6)
    heights = [_ground_z(m, x, y) for x in np.linspace(2.0, 5.0, 9) for y in (-2.0, 1.0)]
    assert max(heights) <= 0.05 + 1e-9 and max(heights) - min(heights) > 0.005


def test_rough_patch_size_and_amplitude(params):
    """The default patch reaches 120 m ahead (a 60 s trot at 2 m/s); length, width and
    amplitude are parameters."""
    m = mjcf.load_model("rough", params, seed=3)
    ahead = [_ground_z(m, x, y) for x in np.linspace(110.0, 124.0, 15) for y in (-2.0, 2.0)]
    assert max(ahead) > 0.005 and max(ahead) <= 0.04 + 1e-9
    assert _ground_z(m, 126.0, 0.0) == pytest.approx(0.0, abs=1e-9)   # past the patch
    small = mjcf.load_model("rough", params, seed=3, amplitude=0.02, length=20.0, width=2.0)
    near = [_ground_z(small, x, y) for x in np.linspace(3.0, 14.0, 12) for y in (-0.8, 0.8)]
    assert max(near) <= 0.02 + 1e-9 and max(near) - min(near) > 0.002
    assert _ground_z(small, 16.0, 0.0) == pytest.approx(0.0, abs=1e-9)
    assert _ground_z(small, 5.0, 1.5) == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ValueError, match="spawn"):
        mjcf.build_world("rough", params, x_start=1.0)


def test_block_world(params):
    m = mjcf.load_model("block", params, block_height=0.1, block_x=1.5, block_y=-0.3)
    assert _ground_z(m, 1.5, -0.3) == pytest.approx(0.1, abs=1e-9)
    assert _ground_z(m, 1.5, 0.3) == pytest.approx(0.0, abs=1e-9)


def test_unknown_world_and_parameter(params):
    with pytest.raises(ValueError, match="flat.*slope.*rough.*pendulum.*block"):
        mjcf.build_world("moon", params)
    with pytest.raises(ValueError, match="slope_dg"):
        mjcf.build_world("slope", params, slope_dg=10)
