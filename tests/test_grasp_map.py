"""The shipped GG-CNN and G* on the emulator's wrist camera: the map marks the object."""

import numpy as np
import pytest

from gadp_stack.core import GripperProfile
from gadp_stack.data.grasp_labels import _teleport
from gadp_stack.grasp.ggcnn import GGCNN, GraspPredictor, save_weights
from gadp_stack.grasp.gstar import gstar
from gadp_stack.object_profile import load_object
from gadp_stack.paths import GRIPPER_DIR, REPO_ROOT
from gadp_stack.sim.config import SimConfig
from gadp_stack.sim.env import PandaSim
from gadp_stack.sim.scene import SceneConfig

WEIGHTS = REPO_ROOT / "models" / "ggcnn" / "ggcnn.safetensors"


def project_to_image(sim, camera, point):
    rot = sim.data.cam_xmat[camera.cam_id].reshape(3, 3)
    p = rot.T @ (point - sim.data.cam_xpos[camera.cam_id])
    f = 0.5 * camera.height / np.tan(np.deg2rad(camera.fovy) / 2)
    return np.array([camera.height / 2 - f * p[1] / -p[2] - 0.5, camera.width / 2 + f * p[0] / -p[2] - 0.5])


# The register of the shipped weights: in G0's own view (their training conditions) the G* disk
# lies on the block's top face. An earlier network trained on flipped depth missed it by 10 px.
@pytest.mark.slow
@pytest.mark.parametrize("offset", [(0.02, -0.01), (-0.015, 0.01)])
def test_gstar_disk_lies_on_the_block_in_g0s_wrist_view(offset):
    """In the network's training conditions (G0, the block): the disk's centre falls on the block's
    top face in the image. Other grippers and the banana are transfer, measured in ggcnn.json."""
    sim = PandaSim(GripperProfile.load(GRIPPER_DIR / "G0.yaml"), SimConfig(scene=SceneConfig(object="block")))
    sim.reset(0)
    pos, _ = sim.object_pose()
    _teleport(sim, np.array([pos[0] + offset[0], pos[1] + offset[1], 0.15]))
    wrist = sim.cameras["wrist"]
    g = gstar(GraspPredictor(WEIGHTS).quality(wrist.render_depth(sim.data)))
    assert g.sum() > 0, "blank map with the object in view"
    centre = np.argwhere(g > 0).mean(axis=0)
    half = load_object("block").extent_m()[1][2]  # the cube's half side
    top = pos + np.array([0.0, 0.0, half])
    expected = project_to_image(sim, wrist, top)
    half_face_px = min(
        np.linalg.norm(project_to_image(sim, wrist, top + d) - expected) for d in ([half, 0, 0], [0, half, 0])
    )
    assert np.linalg.norm(centre - expected) < half_face_px, (centre, expected, half_face_px)
    sim.close()


def test_weights_of_another_network_are_refused(tmp_path):
    import torch

    path = tmp_path / "other.safetensors"
    from safetensors.torch import save_file

    save_file({"layer.weight": torch.zeros(3)}, str(path))
    with pytest.raises(ValueError, match="not GG-CNN weights"):
        GraspPredictor(path)
    save_weights(GGCNN(), tmp_path / "fresh.safetensors")
    assert GraspPredictor(tmp_path / "fresh.safetensors").quality(np.zeros((8, 12))).shape == (8, 12)
