"""The compiled MuJoCo model (its .mjb bytes, hashed) and the placed object pose of every cell x
(G0, G3, G5) x (block, banana), printed one line each (docs/checks/object-files-equality/README.md)."""

import hashlib

import mujoco
import numpy as np

from gadp_stack.cell_profile import load_cell
from gadp_stack.core import GripperProfile
from gadp_stack.paths import GRIPPER_DIR
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.scene import SceneConfig

for cell in ("panda", "iiwa", "gen3"):
    for g in ("G0", "G3", "G5"):
        for obj in ("block", "banana"):
            scene = SceneConfig(object=obj, randomize_object=True, cell=load_cell(cell))
            gripper = GripperProfile.load(GRIPPER_DIR / f"{g}.yaml")
            sim = PandaSim(gripper, SimConfig(render=False, scene=scene))
            model = np.zeros(mujoco.mj_sizeModel(sim.model), np.uint8)
            mujoco.mj_saveModel(sim.model, None, model)
            sim.reset(170001)
            xyz, yaw = sim.object_pose()
            digest = hashlib.sha1(model.tobytes()).hexdigest()
            print(cell, g, obj, digest, [round(float(v), 12) for v in xyz], round(float(yaw), 12))
            sim.close()
