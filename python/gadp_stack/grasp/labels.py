"""Depth images with analytic grasp labels, rendered in MuJoCo, to train GG-CNN (its Cornell
weights cannot be downloaded here).

Each sample places the pink block, the banana or distractor shapes (cylinders, small boxes) at
random poses on the table, sometimes with the bin, and views them with a camera of the wrist
camera's intrinsics from random heights, offsets and small tilts (the hand-eye camera's scale
changes), in half of the samples with finger-like occluders in front of it. The quality label is
1 on an object's surface within `GRASP_RADIUS_M` of its grasp axis (the vertical line through its
grasp centre) and 0 elsewhere (table, bin, fingers); the angle maps hold cos 2θ, sin 2θ of the
jaw direction across the object, the width map the object width / `WIDTH_SCALE_M`.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from gadp_stack.sim.scene import BANANA_ARC_RAD, BANANA_ARC_RADIUS_M, BANANA_SEGMENT_RADIUS_M, SceneConfig

GRASP_RADIUS_M = 0.025
WIDTH_SCALE_M = 0.15
REGION = ((0.35, -0.2), (0.65, 0.2))
FAR_AWAY = (5.0, 5.0, -1.0)


@dataclass(frozen=True)
class Shape:
    name: str
    xml: str
    width_m: float  # jaw opening needed across it
    along_x: bool  # the jaws close across the body's x axis (else across y)


SHAPES = (
    Shape("block", '<geom type="box" size=".025 .025 .025" rgba="1 .45 .7 1"/>', 0.05, True),
    Shape("cylinder", '<geom type="cylinder" size=".02 .04" rgba=".3 .8 .3 1"/>', 0.04, True),
    Shape("small_box", '<geom type="box" size=".015 .035 .02" rgba=".8 .5 .2 1"/>', 0.03, True),
    Shape("banana", "", 0.04, False),
)


def _banana_xml() -> str:
    angles = np.linspace(-BANANA_ARC_RAD / 2, BANANA_ARC_RAD / 2, 6)
    pts = np.stack([BANANA_ARC_RADIUS_M * (np.cos(angles) - 1.0), BANANA_ARC_RADIUS_M * np.sin(angles)], axis=1)
    pts[:, 0] -= pts[:, 0].mean()
    r = BANANA_SEGMENT_RADIUS_M
    return "".join(
        f'<geom type="capsule" fromto="{a[0]} {a[1]} 0 {b[0]} {b[1]} 0" size="{r * (1 - 0.25 * abs(i - 2) / 2)}" rgba=".95 .85 .2 1"/>'
        for i, (a, b) in enumerate(zip(pts[:-1], pts[1:]))
    )


def _model(size: tuple[int, int], fovy: float) -> mujoco.MjModel:
    bodies = "".join(
        f'<body name="{s.name}" pos="{FAR_AWAY[0]} {FAR_AWAY[1]} {FAR_AWAY[2]}"><freejoint/>{s.xml or _banana_xml()}</body>' for s in SHAPES
    )
    walls = "".join(
        f'<geom type="box" pos="{x} {y} .03" size="{sx} {sy} .03" rgba=".2 .4 .85 1"/>'
        for x, y, sx, sy in ((0.095, 0, 0.005, 0.1), (-0.095, 0, 0.005, 0.1), (0, 0.095, 0.1, 0.005), (0, -0.095, 0.1, 0.005))
    )
    xml = f"""<mujoco><visual><global offwidth="{size[1]}" offheight="{size[0]}"/></visual><worldbody>
      <light pos="0.5 0 2" dir="0 0 -1" directional="true"/>
      <geom name="table" type="box" size="1 1 .02" pos=".5 0 -.02" rgba=".55 .45 .35 1"/>
      <body name="bin" mocap="true" pos="{FAR_AWAY[0]} 0 {FAR_AWAY[2]}">{walls}</body>
      <body name="eye" mocap="true" pos=".5 0 .3">
        <camera name="cam" fovy="{fovy}"/>
        <geom name="finger_l" type="box" size=".009 .006 .08" pos="-.05 0 -.12" contype="0" conaffinity="0" rgba=".3 .3 .3 1"/>
        <geom name="finger_r" type="box" size=".009 .006 .08" pos=".05 0 -.12" contype="0" conaffinity="0" rgba=".3 .3 .3 1"/>
      </body>{bodies}</worldbody></mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


def _quat_z(yaw: float) -> np.ndarray:
    return np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


def _look_down(yaw: float, tilt: np.ndarray) -> np.ndarray:
    """Camera quaternion looking down (-z world) with a yaw and small tilts about x and y."""
    q = _quat_z(yaw)  # a camera looks along its -z: unrotated, it looks straight down
    for axis, angle in ((np.array([1.0, 0, 0]), tilt[0]), (np.array([0, 1.0, 0]), tilt[1])):
        r = np.zeros(4)
        mujoco.mju_axisAngle2Quat(r, axis, angle)
        mujoco.mju_mulQuat(q, r, q.copy())
    return q


def render_dataset(count: int, seed: int, scene: SceneConfig = SceneConfig()) -> dict[str, np.ndarray]:
    """`count` labelled samples: depth (N, H, W) and quality, cos, sin, width maps."""
    size = scene.wrist_size
    model = _model(size, scene.wrist_camera_fovy_deg)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    renderer = mujoco.Renderer(model, *size)
    cam = model.camera("cam").id
    f = 0.5 * size[0] / np.tan(np.deg2rad(scene.wrist_camera_fovy_deg) / 2)
    v, u = np.indices(size, dtype=np.float32)
    out = {k: np.zeros((count, *size), dtype=np.float32) for k in ("depth", "quality", "cos", "sin", "width")}
    finger_geoms = {model.geom("finger_l").id, model.geom("finger_r").id}
    body_of_geom = model.geom_bodyid
    for n in range(count):
        placed = rng.choice(len(SHAPES), size=rng.integers(1, 3), replace=False)
        data.qpos[:] = 0
        centres = {}
        (x0, y0), (x1, y1) = REGION
        for i, shape in enumerate(SHAPES):
            adr = model.jnt_qposadr[model.body(shape.name).jntadr[0]]
            yaw = rng.uniform(-np.pi, np.pi)
            if i in placed:
                xy = rng.uniform((x0, y0), (x1, y1))
                half_h = {"block": 0.025, "cylinder": 0.04, "small_box": 0.02, "banana": BANANA_SEGMENT_RADIUS_M}[shape.name]
                data.qpos[adr : adr + 3] = [xy[0], xy[1], half_h]
                centres[model.body(shape.name).id] = (np.array([xy[0], xy[1]]), yaw, shape)
            else:
                data.qpos[adr : adr + 3] = FAR_AWAY
            data.qpos[adr + 3 : adr + 7] = _quat_z(yaw)
        data.mocap_pos[0] = [rng.uniform(0.3, 0.7), rng.uniform(-0.25, 0.25), 0.0] if rng.random() < 0.4 else FAR_AWAY
        target = next(iter(centres.values()))[0]
        eye = np.array([*(target + rng.uniform(-0.08, 0.08, 2)), rng.uniform(0.12, 0.55)])
        data.mocap_pos[1] = eye
        data.mocap_quat[1] = _look_down(rng.uniform(-np.pi, np.pi), rng.uniform(-0.15, 0.15, 2))
        fingers_visible = rng.random() < 0.5
        for g in finger_geoms:
            model.geom_rgba[g, 3] = 1.0 if fingers_visible else 0.0
        mujoco.mj_forward(model, data)
        renderer.enable_depth_rendering()
        renderer.update_scene(data, camera=cam)
        depth = renderer.render().copy()
        renderer.disable_depth_rendering()
        renderer.enable_segmentation_rendering()
        renderer.update_scene(data, camera=cam)
        seg = renderer.render()[..., 0].copy()
        renderer.disable_segmentation_rendering()
        # World points of every pixel.
        pts = np.stack([(u + 0.5 - size[1] / 2) / f * depth, -(v + 0.5 - size[0] / 2) / f * depth, -depth], axis=-1)
        world = pts @ data.cam_xmat[cam].reshape(3, 3).T + data.cam_xpos[cam]
        geom_body = np.where(seg >= 0, body_of_geom[np.clip(seg, 0, None)], -1)
        cam_yaw = np.arctan2(data.cam_xmat[cam].reshape(3, 3)[1, 0], data.cam_xmat[cam].reshape(3, 3)[0, 0])
        for body, (xy, yaw, shape) in centres.items():
            near = np.linalg.norm(world[..., :2] - xy, axis=-1) < GRASP_RADIUS_M
            mask = near & (geom_body == body)
            jaw = yaw + (0.0 if shape.along_x else np.pi / 2) - cam_yaw
            out["quality"][n][mask] = 1.0
            out["cos"][n][mask] = np.cos(2 * jaw)
            out["sin"][n][mask] = np.sin(2 * jaw)
            out["width"][n][mask] = shape.width_m / WIDTH_SCALE_M
        out["depth"][n] = depth
    renderer.close()
    return out
