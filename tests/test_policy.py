"""The diffusion policy: overfitting, sampling shapes and determinism, the projection hook,
the gripper mapping, checkpoint config checks. Tiny networks, synthetic data."""

import dataclasses
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gadp_stack.core import PROPRIO_WIDTH_COLUMN, GripperMapping, GripperProfile
from gadp_stack.paths import GRIPPER_DIR
from gadp_stack.policy.checkpoint import CheckpointError, load_policy, read_config, read_record, save_policy
from gadp_stack.policy.config import PolicyConfig, ProjectionConfig, method_config, shipped_checkpoint
from gadp_stack.policy.observation import ObservationPipeline
from gadp_stack.policy.policy import GADPPolicy, Sampler
from gadp_stack.seeds import COLLECTION_SEEDS
from gadp_stack.torch_runtime import torch

TINY = PolicyConfig(
    point_count=32,
    map_size=16,
    wrist_input="rgb",
    point_dims=(16, 32),
    point_feature=32,
    state_dims=(16, 16),
    map_feature=16,
    down_dims=(16, 32),
    step_embed_dim=16,
)


def batch(n=8, seed=0, cfg=TINY):
    g = torch.Generator().manual_seed(seed)
    return {
        "points": torch.rand((n, cfg.n_obs_steps, cfg.point_count, 3), generator=g),
        "state": torch.rand((n, cfg.n_obs_steps, 7), generator=g),
        "map": torch.rand((n, cfg.n_obs_steps, 3, cfg.map_size, cfg.map_size), generator=g),
        "action": torch.rand((n, cfg.horizon, 8), generator=g) * 0.04 - 0.02,
    }


def fitted(cfg=TINY, data=None):
    torch.manual_seed(0)
    policy = GADPPolicy(cfg)
    data = data or batch(cfg=cfg)
    policy.state_norm.fit(data["state"].flatten(0, 1).numpy())
    policy.action_norm.fit(data["action"].flatten(0, 1).numpy())
    return policy, data


@pytest.mark.slow
def test_the_policy_overfits_a_tiny_dataset():
    policy, data = fitted()
    opt = torch.optim.AdamW(policy.parameters(), lr=3e-3)
    first = None
    for _ in range(300):
        loss = policy.loss(data)
        first = first if first is not None else loss.item()
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert loss.item() < first / 10, (first, loss.item())
    profile = GripperProfile.load(GRIPPER_DIR / "G0.yaml")
    cfg = dataclasses.replace(TINY, projection=ProjectionConfig(enabled=False))
    policy.cfg = cfg
    out = Sampler(policy, profile, seed=0).sample(
        data["points"][0].numpy(), data["state"][0].numpy(), data["map"][0].numpy(), np.array([0.5, 0.0, 0.3])
    )
    target = data["action"][0, cfg.action_start : cfg.action_start + cfg.n_action_steps].numpy()
    assert np.abs(out.actions - target).max() < 0.01


def test_sampling_shapes_and_determinism_under_a_seed():
    policy, data = fitted()
    profile = GripperProfile.load(GRIPPER_DIR / "G1.yaml")
    obs = (
        data["points"][0].numpy(),
        data["state"][0].numpy(),
        data["map"][0].numpy(),
        np.array([0.5, 0.0, 0.2]),
    )
    a = Sampler(policy, profile, seed=4).sample(*obs)
    b = Sampler(policy, profile, seed=4).sample(*obs)
    c = Sampler(policy, profile, seed=5).sample(*obs)
    assert a.actions.shape == (TINY.n_action_steps, 8)
    assert np.array_equal(a.actions, b.actions)
    assert not np.array_equal(a.actions, c.actions)


@pytest.mark.parametrize("name", ["G1", "G4", "G5"])
def test_the_projection_hook_keeps_every_chunk_safe_for_the_mounted_gripper(name):
    policy, data = fitted()
    # Untrained networks: chunks go anywhere. Start just above the safe height and push down.
    policy.action_norm.offset.copy_(policy.action_norm.offset + torch.tensor([0, 0, 0.5, 0, 0, 0, 0, 0]))
    profile = GripperProfile.load(GRIPPER_DIR / f"{name}.yaml")
    safe = 0.01 + profile.fingertip_below_tcp_m
    for seed in range(10):
        start = np.array([0.5, 0.0, safe + 0.005])
        out = Sampler(policy, profile, seed=seed).sample(
            data["points"][0].numpy(), data["state"][0].numpy(), data["map"][0].numpy(), start
        )
        path = start[2] + np.cumsum(out.actions[:, 2])
        assert np.all(path - profile.fingertip_below_tcp_m >= 0.01 - 1e-9), (seed, path)
        assert out.projection_status in ("unchanged", "solved")


def test_mapping_is_applied_to_the_state_the_policy_sees():
    g0, g1 = (GripperProfile.load(GRIPPER_DIR / f"{n}.yaml") for n in ("G0", "G1"))
    mapping = GripperMapping(g0, g1)
    proprio = np.array([[0.5, 0.0, 0.07, np.pi, 0.0, 0.0, 0.115]])
    on = ObservationPipeline(TINY, None).state(proprio, mapping)
    off = ObservationPipeline(dataclasses.replace(TINY, use_mapping=False), None).state(proprio, mapping)
    assert on[0, 2] == pytest.approx(0.07 - 0.035) and on[0, 6] == pytest.approx(0.08)
    assert off[0, 2] == pytest.approx(0.07) and off[0, 6] == pytest.approx(0.115)


def test_a_jaw_width_outside_the_demonstrated_range_reads_as_its_nearest_bound():
    policy, data = fitted()
    widths = data["state"][..., PROPRIO_WIDTH_COLUMN]
    lo, hi = float(widths.min()), float(widths.max())
    state = data["state"][:1].clone()
    points, grasp_map = data["points"][:1], data["map"][:1]

    def encoded(width):
        s = state.clone()
        s[..., PROPRIO_WIDTH_COLUMN] = width
        return policy.encode(points, s, grasp_map)

    with torch.no_grad():
        assert torch.equal(encoded(lo - 0.01), encoded(lo - 1.0))
        assert torch.allclose(encoded(lo - 0.01), encoded(lo), atol=1e-5)
        assert torch.allclose(encoded(hi + 0.01), encoded(hi), atol=1e-5)
        assert not torch.allclose(encoded(lo), encoded(hi))  # inside the range the width still counts
        other = state.clone()
        other[..., 0] += 5.0  # the other state columns are not held to the range
        moved = policy.encode(points, other, grasp_map)
        assert not torch.allclose(moved, policy.encode(points, state, grasp_map))


def test_a_checkpoint_with_another_config_is_refused(tmp_path):
    policy, _ = fitted()
    path = tmp_path / "tiny.safetensors"
    save_policy(policy, path, {"command": "test"})
    assert load_policy(path, expect=TINY).cfg == TINY
    other = dataclasses.replace(TINY, down_dims=(16, 64))
    with pytest.raises(CheckpointError, match="down_dims"):
        load_policy(path, expect=other)
    (tmp_path / "bad.safetensors").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="bad.safetensors: not a readable safetensors file"):
        load_policy(tmp_path / "bad.safetensors")


def test_configs_are_validated():
    with pytest.raises(ValueError, match="n_action_steps"):
        PolicyConfig(n_action_steps=4)
    with pytest.raises(ValueError, match="projection.mode"):
        ProjectionConfig(mode="fast")
    assert PolicyConfig.from_json(TINY.to_json()) == TINY


@pytest.mark.slow
def test_the_paper_preset_builds_and_takes_a_training_step():
    from gadp_stack.policy.config import PRESETS

    cfg = PRESETS["paper"]
    policy, data = fitted(cfg, batch(n=2, cfg=dataclasses.replace(cfg, wrist_input="rgb")))
    data["map"] = data["map"][:, :, :1]  # G* has one channel
    loss = policy.loss(data)
    loss.backward()
    assert torch.isfinite(loss)
    assert sum(p.numel() for p in policy.parameters()) > 15e6


def test_the_device_is_chosen_or_refused_by_name():
    from gadp_stack.torch_runtime import device

    assert device("cpu") == torch.device("cpu")
    assert device("auto") == torch.device("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(ValueError, match="expected auto, cpu, cuda"):
        device("tpu")
    missing = f"cuda:{torch.cuda.device_count()}"  # one past the last CUDA device, if any
    with pytest.raises(ValueError, match=f"'{missing}': this machine has {torch.cuda.device_count()}"):
        device(missing)


@pytest.mark.slow
def test_gadp_train_refuses_a_device_it_does_not_have(tmp_path):
    import subprocess
    import sys

    missing = f"cuda:{torch.cuda.device_count()}"
    r = subprocess.run(
        [sys.executable, "-m", "gadp_stack.cli", "train", "--data", str(tmp_path / "none.zarr")]
        + ["--device", missing, "--out", str(tmp_path / "p.safetensors")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and missing in r.stderr, r.stderr


@pytest.mark.slow
def test_gadp_train_resumes_only_its_own_run_and_never_replaces_a_finished_checkpoint(tmp_path):
    import subprocess
    import sys

    def gadp(*args):
        r = subprocess.run(
            [sys.executable, "-m", "gadp_stack.cli", *args], capture_output=True, text=True, timeout=300
        )
        assert "Traceback" not in r.stderr, r.stderr
        return r

    data, out = tmp_path / "demos.zarr", tmp_path / "p.safetensors"
    state = out.with_suffix(".train-state.pt")
    assert gadp("collect", "--gripper", "G0", "--episodes", "1", "--out", str(data)).returncode == 0
    train = ("train", "--data", str(data), "--steps", "2", "--batch", "8", "--device", "cpu")
    train += ("--out", str(out))
    assert gadp(*train).returncode == 0
    assert out.exists() and not state.exists()  # a finished run leaves nothing to resume
    finished = out.read_bytes()
    r = gadp(*train)
    assert r.returncode == 2 and f"refused: {out} exists" in r.stderr and "--overwrite" in r.stderr
    assert out.read_bytes() == finished
    # The saved state of another run at --out is never resumed into this one.
    torch.save({"run": {"steps": 1}}, state)
    r = gadp(*train)
    assert r.returncode == 2 and "belongs to another run" in r.stderr, r.stderr
    assert out.read_bytes() == finished
    # --overwrite starts afresh: that state is discarded and the run ends finished.
    assert gadp(*train, "--overwrite").returncode == 0
    assert not state.exists()
    assert "--overwrite" in json.loads(out.with_suffix(".json").read_text())["record"]["command"]
    # Every dataset is checked, by name, before any is loaded.
    missing = tmp_path / "none.zarr"
    r = gadp("train", "--data", str(data), str(missing), "--out", str(tmp_path / "q.safetensors"))
    assert r.returncode == 2 and "none.zarr: no such dataset folder" in r.stderr, r.stderr


def test_dp3_reads_no_wrist_image_and_old_checkpoints_read_as_before(tmp_path):
    cfg = method_config("dp3")
    assert (cfg.map_channels, cfg.use_mapping, cfg.projection.enabled) == (0, False, False)
    tiny = dataclasses.replace(TINY, method="dp3", wrist_input="none")
    policy, data = fitted(tiny, {**batch(cfg=tiny), "map": torch.zeros((8, tiny.n_obs_steps, 0, 16, 16))})
    assert policy.map is None and not any(name.startswith("map.") for name, _ in policy.named_parameters())
    # The condition is the points and the state only.
    cond = policy.encode(data["points"], data["state"], data["map"])
    assert cond.shape[-1] == tiny.n_obs_steps * (tiny.point_feature + tiny.state_dims[-1])
    assert torch.isfinite(policy.loss(data))
    empty = ObservationPipeline(tiny, None).maps(np.zeros((3, 8, 8)), np.zeros((3, 8, 8, 3), np.uint8))
    assert empty.shape == (3, 0, 16, 16)
    # A checkpoint written before the methods stored `use_gstar`; it reads as G* or RGB.
    legacy = json.loads(TINY.to_json())
    del legacy["method"], legacy["wrist_input"]
    assert PolicyConfig.from_json(json.dumps({**legacy, "use_gstar": True})).wrist_input == "gstar"
    assert PolicyConfig.from_json(json.dumps({**legacy, "use_gstar": False})).wrist_input == "rgb"
    with pytest.raises(ValueError, match="method = 'dp4'"):
        dataclasses.replace(TINY, method="dp4")


@settings(max_examples=60, deadline=None)
@given(
    h=st.integers(2, 24),
    w=st.integers(2, 24),
    data=st.data(),
)
def test_the_spatial_softmax_reads_where_a_peak_is(h, w, data):
    from gadp_stack.policy.networks import SpatialSoftmax

    i, j = data.draw(st.integers(0, h - 1)), data.draw(st.integers(0, w - 1))
    image = torch.zeros((1, 1, h, w))
    image[0, 0, i, j] = 60.0  # a softmax of one peak puts all its weight there
    x, y = SpatialSoftmax()(image)[0].tolist()
    assert x == pytest.approx(-1.0 + 2.0 * j / (w - 1), abs=1e-4)
    assert y == pytest.approx(-1.0 + 2.0 * i / (h - 1), abs=1e-4)


def test_a_spatial_softmax_policy_trains_and_round_trips_its_checkpoint(tmp_path):
    cfg = dataclasses.replace(TINY, map_pool="spatial_softmax")
    policy, data = fitted(cfg)
    assert torch.isfinite(policy.loss(data))
    save_policy(policy, tmp_path / "p.safetensors", {})
    assert load_policy(tmp_path / "p.safetensors").cfg.map_pool == "spatial_softmax"
    # A checkpoint written before the field pooled by averaging, and still reads so.
    legacy = json.loads(TINY.to_json())
    for key in ("map_pool", "cloud_shift_m", "front_input", "point_input"):
        del legacy[key]
    old = PolicyConfig.from_json(json.dumps(legacy))
    assert (old.map_pool, old.cloud_shift_m, old.front_input, old.point_input) == ("avg", 0.0, "none", True)
    # The paper preset's ResNet-18 keeps torchvision's module names whichever the pool.
    from gadp_stack.policy.networks import map_encoder

    for pool in ("avg", "spatial_softmax"):
        names = {name.split(".")[0] for name, _ in map_encoder("resnet18", 1, 8, pool).named_parameters()}
        assert {"conv1", "layer4", "fc"} <= names, (pool, names)
    with pytest.raises(ValueError, match="map_pool = 'max'"):
        dataclasses.replace(TINY, map_pool="max")
    with pytest.raises(ValueError, match="cloud_shift_m = 0.5"):
        dataclasses.replace(TINY, cloud_shift_m=0.5)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31), shift=st.floats(0.0, 0.1))
def test_a_cloud_shift_moves_each_sample_rigidly_in_x_y_within_its_bound(seed, shift):
    from gadp_stack.training.policy_data import shift_clouds

    points = torch.rand((5, 2, 7, 3), generator=torch.Generator().manual_seed(seed))
    moved = shift_clouds(points, shift, torch.Generator().manual_seed(seed))
    offset = moved - points
    # One offset per sample: the same over its history and its points, none in z.
    assert torch.allclose(offset, offset[:, :1, :1].expand_as(offset), atol=1e-6)
    assert torch.all(offset[..., 2] == 0)
    assert torch.all(offset[..., :2].abs() <= shift + 1e-6)
    if shift > 1e-3:  # a real shift: every sample moved, each by its own offset
        per_sample = offset[:, 0, 0, :2]
        assert torch.all(per_sample.abs().sum(dim=-1) > 0)
        assert len({tuple(row.tolist()) for row in per_sample}) == len(per_sample)


def test_gstar_maps_are_cached_beside_the_dataset_and_never_read_stale(tmp_path, monkeypatch):
    from gadp_stack.grasp.ggcnn import GraspPredictor
    from gadp_stack.paths import GGCNN_WEIGHTS
    from gadp_stack.training.policy_data import wrist_maps

    cfg = dataclasses.replace(TINY, wrist_input="gstar")
    pipeline = ObservationPipeline(cfg, GraspPredictor(GGCNN_WEIGHTS))
    depth = np.random.default_rng(0).uniform(0.2, 0.4, (2, 64, 64)).astype(np.float32)
    dataset = tmp_path / "demo.zarr"
    first = wrist_maps(dataset, {"wrist_depth": depth}, pipeline)
    assert len(list(tmp_path.glob(".demo.zarr.gstar-*.npy"))) == 1

    def recompute(*_):
        raise AssertionError("the cache was not read")

    def read_from_cache(d):  # the maps of depth frames `d`, which must come from the cache
        with monkeypatch.context() as m:
            m.setattr(pipeline, "wrist_view", recompute)
            return wrist_maps(dataset, {"wrist_depth": d}, pipeline)

    assert np.array_equal(read_from_cache(depth), first)
    # Other frames are another key: computed again, never the stale maps.
    other = wrist_maps(dataset, {"wrist_depth": depth[::-1].copy()}, pipeline)
    assert np.array_equal(other, first[::-1])
    assert len(list(tmp_path.glob(".demo.zarr.gstar-*.npy"))) == 2
    # Using the first key again makes the second the least recently used: a third key prunes it,
    # and the first and third stay cached.
    read_from_cache(depth)
    third = wrist_maps(dataset, {"wrist_depth": 2.0 * depth}, pipeline)
    assert len(list(tmp_path.glob(".demo.zarr.gstar-*.npy"))) == 2
    assert np.array_equal(read_from_cache(depth), first)
    assert np.array_equal(read_from_cache(2.0 * depth), third)


def test_dp_reads_two_rgb_views_and_no_point_cloud(tmp_path):
    from gadp_stack.training.policy_data import wrist_maps

    cfg = method_config("dp")
    assert (cfg.point_input, cfg.wrist_channels, cfg.front_channels) == (False, 3, 3)
    assert (cfg.use_mapping, cfg.projection.enabled) == (False, False)
    tiny = dataclasses.replace(TINY, **{k: getattr(cfg, k) for k in ("method", "front_input", "point_input")})
    data = batch(cfg=tiny)
    data["map"] = torch.rand((8, tiny.n_obs_steps, 6, 16, 16))
    policy, data = fitted(tiny, data)
    assert policy.points is None and policy.front is not None
    cond = policy.encode(data["points"], data["state"], data["map"])
    assert cond.shape[-1] == tiny.n_obs_steps * (tiny.state_dims[-1] + 2 * tiny.map_feature)
    # The fixed view is the image's last three channels: changing it changes the condition.
    other = data["map"].clone()
    other[:, :, 3:] = 0.0
    assert not torch.allclose(cond, policy.encode(data["points"], data["state"], other))
    pipeline = ObservationPipeline(tiny, None)
    wrist = np.zeros((2, 8, 8, 3), np.uint8)
    front = np.full((2, 8, 8, 3), 255, np.uint8)
    maps = pipeline.maps(np.zeros((2, 8, 8)), wrist, front)
    assert maps.shape == (2, 6, 16, 16) and maps[:, :3].max() == 0.0 and maps[:, 3:].min() == 1.0
    # A dataset recorded before the fixed camera's RGB was is refused, naming the array.
    old = {"wrist_depth": np.zeros((2, 8, 8), np.float32), "wrist_rgb": wrist}
    with pytest.raises(ValueError, match="no data/front_rgb"):
        wrist_maps(tmp_path / "old.zarr", old, pipeline)
    with pytest.raises(ValueError, match="point_input = False with no camera image"):
        dataclasses.replace(TINY, wrist_input="none", point_input=False)


@pytest.mark.parametrize("method", ["ours", "ours-no-gstar", "dp3", "dp"])
def test_each_methods_shipped_checkpoint_is_that_method_small_and_trained_on_g0_block_demos_only(method):
    path = shipped_checkpoint(method)
    assert path.stat().st_size < 25_000_000  # the bound on a shipped baseline
    assert read_config(path).method == method
    parts = read_record(path)["training_data"]
    assert parts and all(p["grippers"] == ["G0"] and p["objects"] == ["block"] for p in parts)
    seeds = [s for p in parts for s in p["seeds"]]
    assert len(set(seeds)) == len(seeds) == 180 and all(s in COLLECTION_SEEDS for s in seeds)


@pytest.mark.parametrize(
    ("change", "option"),
    [
        ({"steps": 0}, "--steps 0"),
        ({"batch": 0}, "--batch 0"),
        ({"lr": -1.0}, "--lr -1.0"),
        ({"data": ()}, "--data"),
    ],
)
def test_a_training_run_is_validated_when_it_is_made(tmp_path, change, option):
    from gadp_stack.training.policy import TrainConfig, TrainingRefused

    given = {"data": (tmp_path / "d.zarr",), "out": tmp_path / "p.safetensors", "steps": 2, "batch": 8}
    given.update(lr=3e-4, seed=0, command="gadp train")
    TrainConfig(**given)
    with pytest.raises(TrainingRefused, match=option):
        TrainConfig(**{**given, **change})
