"""DIR/video.mp4 of a scenario run, rendered offline from its bag (no rclpy).

The robot is posed from the recorded /ground_truth/odom (torso) and /joint_states (joints) of
every tick in a MuJoCo model of the scenario's world, and drawn with the sim core's offscreen
renderer (MUJOCO_GL=egl: no display needed; the "track" camera follows the torso). The sim
does not publish the pendulum's state, so in the pendulum world the pendulum is re-simulated
here: held until the scenario's release_pendulum time, then integrated by MuJoCo against the
recorded robot motion (the robot is re-posed every tick, only the pendulum moves freely). Its
swing and strike are therefore close to, not exactly, the run's. Rendering is done off the
lockstep loop, so it cannot change the run. Needs imageio + imageio-ffmpeg (which ships an
ffmpeg binary; scripts/requirements.txt).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from scalf_tools.scenario.model import WORLD_PARAMS, Scenario

WIDTH, HEIGHT, FPS = 480, 270, 20   # software EGL here: about 0.1 s per frame at this size


def _world_kwargs(sc: Scenario) -> dict[str, Any]:
    """SimCore world parameters of the scenario (the sim node's mapping)."""
    names = {"pendulum_height": "pivot_height", "pendulum_x": "pivot_x",
             "rough_seed": "seed"}
    kw = {names.get(k, k): v for k, v in sc.world_params.items()
          if k in WORLD_PARAMS[sc.world]}
    if sc.world == "pendulum":
        kw.pop("friction", None)
    return kw


def _series(bag: Any) -> tuple[Any, dict[int, Any]]:
    from scalf_tools.evaluation.run_data import _load_pose, _stamp

    gt = _load_pose(bag, "/ground_truth/odom")
    if gt is None:
        raise ValueError("no /ground_truth/odom in the bag")
    js: dict[int, Any] = {}
    for m in bag.messages(["/joint_states"]):
        o = bag.deserialize(m)
        js.setdefault(_stamp(o), (list(o.name), np.array(o.position), np.array(o.velocity)))
    return gt, js


def render_video(sc: Scenario, bag_path: Path, out: Path, fps: int = FPS,
                 width: int = WIDTH, height: int = HEIGHT) -> tuple[str | None, str]:
    """Write the video; return (path, '') or (None, why not)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import imageio.v2 as imageio
        import imageio_ffmpeg  # noqa: F401 - the writer needs its ffmpeg binary
    except ImportError as exc:
        return None, (f"imageio / imageio-ffmpeg not installed ({exc}); run scripts/setup.sh")
    try:
        import mujoco

        from scalf_description.params import joint_order
        from scalf_sim.sim_core import SimCore
        from scalf_tools.bag import open_bag

        core = SimCore(sc.world, _world_kwargs(sc))
        model, data = core.model, core.data
        renderer = mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # noqa: BLE001 - no OpenGL here: say so, do not fail the run
        return None, f"offscreen rendering is not available ({type(exc).__name__}: {exc})"
    release = sc.first_event("release_pendulum")
    with open_bag(bag_path, quiet=True) as bag:
        gt, js = _series(bag)
    idx: np.ndarray | None = None
    frames = 0
    next_t = 0.0
    n_sub = core.n_substeps
    rq, rv = core._root_q, core._root_v
    pend = core._pend_q is not None
    try:
        writer = imageio.get_writer(str(out), fps=fps, codec="libx264", quality=7,
                                    macro_block_size=1, ffmpeg_log_level="error")
    except Exception as exc:  # noqa: BLE001 - ffmpeg missing or broken
        return None, f"cannot open the video writer ({exc})"
    from scipy.spatial.transform import Rotation

    with writer:
        for k, t in enumerate(gt.t):
            row = js.get(int(gt.stamp[k]))
            if row is None:
                continue
            names, q, qd = row
            if idx is None:
                idx = joint_order(names)
            x, y, z, w = gt.quat[k]
            data.qpos[rq:rq + 3] = gt.pos[k]
            data.qpos[rq + 3:rq + 7] = (w, x, y, z)
            data.qpos[core._qadr] = q[idx]
            r = Rotation.from_quat(gt.quat[k])
            data.qvel[rv:rv + 3] = r.apply(gt.v_body[k])
            data.qvel[rv + 3:rv + 6] = gt.w_body[k]
            data.qvel[core._vadr] = qd[idx]
            if pend:
                if release is not None and t >= release.t - 1e-9:
                    data.eq_active[core._pend_eq] = 0
                data.time = t
                for _ in range(n_sub):   # only the pendulum's state survives the re-pose
                    mujoco.mj_step(model, data)
                    data.qpos[rq:rq + 3] = gt.pos[k]
                    data.qpos[rq + 3:rq + 7] = (w, x, y, z)
                    data.qpos[core._qadr] = q[idx]
            mujoco.mj_forward(model, data)
            if t + 1e-9 < next_t:
                continue
            next_t += 1.0 / fps
            renderer.update_scene(data, camera="track")
            for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
                         mujoco.mjtRndFlag.mjRND_SKYBOX):
                renderer.scene.flags[flag] = False
            writer.append_data(renderer.render())
            frames += 1
    renderer.close()
    if frames == 0:
        out.unlink(missing_ok=True)
        return None, "no frames: the bag has no matching /ground_truth/odom and /joint_states"
    return str(out), f"{frames} frames at {fps} fps, {width}x{height}"
