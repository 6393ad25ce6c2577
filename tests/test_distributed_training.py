"""Data-parallel training (`training/distributed.py`): two torchrun ranks on the CPU (gloo) train the
weights one process trains on the same global batch, and torchrun's variables are read strictly."""

import json
import shutil
import subprocess
import sys

import pytest
from safetensors.torch import load_file

from gadp_stack.training.distributed import DistributedError, Ranks, from_environment


def test_ranks_come_from_torchrun_s_variables_or_default_to_one():
    assert from_environment({}) == Ranks(0, 1, 0)
    assert from_environment({"RANK": "1", "WORLD_SIZE": "2", "LOCAL_RANK": "1"}) == Ranks(1, 2, 1)
    for broken in ({"WORLD_SIZE": "2"}, {"RANK": "x", "WORLD_SIZE": "2"}, {"RANK": "2", "WORLD_SIZE": "2"}):
        with pytest.raises(DistributedError):
            from_environment(broken)


def test_each_rank_takes_its_rows_of_a_global_batch_that_splits_evenly():
    assert [Ranks(r, 4).rows(8) for r in range(4)] == [slice(0, 2), slice(2, 4), slice(4, 6), slice(6, 8)]
    with pytest.raises(DistributedError, match="--batch 6: the global batch must split evenly over the 4"):
        Ranks(0, 4).rows(6)


def _run(args, env=None, timeout=600):
    r = subprocess.run(args, capture_output=True, text=True, timeout=timeout, env=env)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr[-3000:]
    return r


@pytest.mark.slow
def test_two_ranks_train_the_weights_one_process_trains(tmp_path):
    data = tmp_path / "demos.zarr"
    _run(
        [
            sys.executable,
            "-m",
            "gadp_stack.cli",
            "collect",
            "--gripper",
            "G0",
            "--episodes",
            "1",
            "--out",
            str(data),
        ]
    )
    train = ["-m", "gadp_stack.cli", "train", "--data", str(data), "--steps", "4", "--batch", "8"]
    train += ["--device", "cpu", "--seed", "3"]
    one, two, other = (tmp_path / f"{n}.safetensors" for n in ("one", "two", "other-seed"))
    _run([sys.executable, *train, "--out", str(one)])
    torchrun = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2"]
    # On a copy without G*'s cache: rank 0 computes it while the other waits, then reads it.
    fresh = tmp_path / "fresh.zarr"
    shutil.copytree(data, fresh)
    assert not list(tmp_path.glob(".fresh.zarr.gstar-*"))
    fresh_train = [a if a != str(data) else str(fresh) for a in train]
    _run([*torchrun, *fresh_train, "--out", str(two)])
    assert len(list(tmp_path.glob(".fresh.zarr.gstar-*.npy"))) == 1
    _run([sys.executable, *train[:-1], "4", "--out", str(other)])
    a, b, c = load_file(one), load_file(two), load_file(other)
    assert a.keys() == b.keys() and len(a) > 10

    def steps_apart(x, y):
        """How far apart two weight tensors lie, in float16 steps (the checkpoint's precision) at the
        tensor's largest weight."""
        x, y = x.float(), y.float()
        return ((x - y).abs().max() / (x.abs().max().clamp(min=2.0**-14) * 2.0**-10)).item()

    # The gradient sums' order aside, the same weights: within two float16 steps at each tensor's scale.
    assert max(steps_apart(a[k], b[k]) for k in a) <= 2.0
    # Four steps with another seed's noise and batches move weights hundreds of such steps.
    assert max(steps_apart(a[k], c[k]) for k in a) > 100.0
    records = [json.loads(p.with_suffix(".json").read_text())["record"] for p in (one, two)]
    assert [(r["ranks"], r["batch_per_rank"]) for r in records] == [(1, 8), (2, 4)]
    assert records[0]["final_loss_mean_last_100"] == pytest.approx(
        records[1]["final_loss_mean_last_100"], rel=1e-4
    )
    assert not (tmp_path / "two.train-state.pt").exists()


@pytest.mark.slow
def test_a_global_batch_that_does_not_split_over_the_ranks_is_refused(tmp_path):
    torchrun = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2"]
    r = subprocess.run(
        [*torchrun, "-m", "gadp_stack.cli", "train", "--data", str(tmp_path / "none.zarr"), "--batch", "7"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode != 0 and "--batch 7: the global batch must split evenly over the 2 ranks" in r.stderr
