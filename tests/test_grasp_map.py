"""The shipped GG-CNN and G* on the emulator's wrist camera: the map marks the object."""

import numpy as np
import pytest

from gadp_stack.core import GripperProfile
from gadp_stack.grasp.ggcnn import GGCNN, GraspPredictor, save_weights
from gadp_stack.grasp.gstar import gstar
from gadp_stack.grasp.labels import _teleport
from gadp_stack.paths import GRIPPER_DIR, REPO_ROOT
from gadp_stack.sim.env import PandaSim, SimConfig
from gadp_stack.sim.scene import SceneConfig

WEIGHTS = REPO_ROOT / "models" / "ggcnn" / "ggcnn.safetensors"


def project_to_image(sim, camera, point):
    rot = sim.data.cam_xmat[camera.cam_id].reshape(3, 3)
    p = rot.T @ (point - sim.data.cam_xpos[camera.cam_id])
    f = 0.5 * camera.height / np.tan(np.deg2rad(camera.fovy) / 2)
    return np.array([camera.height / 2 - f * p[1] / -p[2] - 0.5, camera.width / 2 + f * p[0] / -p[2] - 0.5])


@pytest.mark.parametrize("gripper, obj", [("G0", "block"), ("G5", "block"), ("G3", "banana")])
def test_gstar_disk_lies_on_the_object_in_the_wrist_view(gripper, obj):
    sim = PandaSim(GripperProfile.load(GRIPPER_DIR / f"{gripper}.yaml"), SimConfig(scene=SceneConfig(object=obj)))
    sim.reset(0)
    pos, _ = sim.object_pose()
    _teleport(sim, np.array([pos[0] + 0.02, pos[1] - 0.01, 0.15]))
    wrist = sim.cameras["wrist"]
    g = gstar(GraspPredictor(WEIGHTS).quality(wrist.render_depth(sim.data)))
    assert g.sum() > 0, "blank map with the object in view"
    centre = np.argwhere(g > 0).mean(axis=0)
    expected = project_to_image(sim, wrist, pos)
    assert np.linalg.norm(centre - expected) < 10, (centre, expected)


def test_weights_of_another_network_are_refused(tmp_path):
    import torch

    path = tmp_path / "other.safetensors"
    from safetensors.torch import save_file

    save_file({"layer.weight": torch.zeros(3)}, str(path))
    with pytest.raises(ValueError, match="not GG-CNN weights"):
        GraspPredictor(path)
    save_weights(GGCNN(), tmp_path / "fresh.safetensors")
    assert GraspPredictor(tmp_path / "fresh.safetensors").quality(np.zeros((8, 12))).shape == (8, 12)
