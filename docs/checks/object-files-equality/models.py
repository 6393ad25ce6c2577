"""The compiled MuJoCo model (its .mjb bytes, hashed) and the placed object pose of every cell x
(G0, G3, G5) x (block, banana), printed one line each (docs/checks/object-files-equality/README.md)."""
import sys, hashlib, mujoco, tempfile, os
from gadp_stack.core import GripperProfile
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.scene import SceneConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.cell_profile import load_cell
from gadp_stack.paths import GRIPPER_DIR
out = {}
for cell in ("panda","iiwa","gen3"):
    for g in ("G0","G3","G5"):
        for obj in ("block","banana"):
            sim = PandaSim(GripperProfile.load(GRIPPER_DIR/f"{g}.yaml"), SimConfig(render=False, scene=SceneConfig(object=obj, randomize_object=True, cell=load_cell(cell))))
            f = tempfile.mktemp(suffix=".mjb"); mujoco.mj_saveModel(sim.model, f, None)
            h = hashlib.sha1(open(f,'rb').read()).hexdigest(); os.unlink(f)
            sim.reset(170001)
            pose = sim.object_pose()
            print(cell, g, obj, h, [round(float(v), 12) for v in pose[0]], round(float(pose[1]), 12))
            sim.close()
