"""Cell profiles through the Python API and the CLI: the shipped cells, one invalid fixture per
rule (each refused by the core naming the field), the committed schema, the typed view."""

import json

import jsonschema
import pytest
import yaml

from conftest import refused_field, run_gadp
from gadp_stack.cell_profile import CellSpec, default_cell, load_cell, spec_of
from gadp_stack.core import CellError, CellProfile, cell_json_schema
from gadp_stack.paths import CELL_DIR, CELL_SCHEMA, REPO_ROOT

FIXTURES = REPO_ROOT / "tests" / "fixtures" / "cells"
INVALID = sorted(FIXTURES.glob("invalid-*.yaml"))
VALID = sorted(CELL_DIR.glob("*.yaml")) + sorted(FIXTURES.glob("valid-*.yaml"))
SCHEMA = json.loads(CELL_SCHEMA.read_text())


def test_the_committed_schema_is_the_core_s():
    assert CELL_SCHEMA.read_text() == cell_json_schema()


@pytest.mark.parametrize("path", VALID, ids=lambda p: p.name)
def test_valid_cells_load_and_conform_to_the_committed_schema(path):
    cell = CellProfile.load(path)
    jsonschema.validate(yaml.safe_load(path.read_text()), SCHEMA)
    assert spec_of(cell).name == cell.name


@pytest.mark.parametrize("path", INVALID, ids=lambda p: p.name)
def test_each_invalid_fixture_is_refused_naming_its_field(path):
    with pytest.raises(CellError) as refused:
        CellProfile.load(path)
    assert refused.value.field == refused_field(path), str(refused.value)
    assert refused.value.file == str(path)
    assert refused.value.field in str(refused.value)


def test_there_is_an_invalid_fixture_for_every_rule_the_core_checks():
    """One fixture per refused field path family: a new rule comes with its fixture."""
    assert len(INVALID) >= 40
    assert len({refused_field(p) for p in INVALID}) >= 30


def test_the_typed_view_reads_every_field_and_round_trips():
    cell = default_cell()
    spec = CellSpec.of(cell)
    assert json.loads(cell.to_json()) == json.loads(json.dumps(_as_plain(spec)))
    assert CellProfile.from_yaml(cell.to_json()) == cell  # JSON is YAML: the same cell, the same id


def _as_plain(spec):
    import msgspec

    return msgspec.to_builtins(spec)


def test_a_cell_pickles_to_the_same_cell_and_hashes_by_content():
    import pickle

    cell = default_cell()
    back = pickle.loads(pickle.dumps(cell))
    assert back == cell and hash(back) == hash(cell) and back.id == cell.id


def test_a_name_resolves_under_configs_cells_and_a_path_as_itself(tmp_path):
    assert load_cell("panda") == default_cell()
    copy = tmp_path / "mine.yaml"
    copy.write_text((CELL_DIR / "panda.yaml").read_text())
    assert load_cell(str(copy)) == default_cell()


def test_the_bin_s_boxes_come_first_then_the_cell_s_own():
    fixture = CellProfile.load(FIXTURES / "valid-extra-keepout.yaml")
    assert fixture.keepout_boxes()[: len(fixture.bin_keepout_boxes())] == fixture.bin_keepout_boxes()
    assert fixture.keepout_boxes()[-1] == ((0.2, -0.4, 0.0), (0.3, 0.4, 0.02))
    assert len(fixture.safety_constraints().keepout_boxes) == 6


def test_cells_check_lists_the_shipped_cells_and_refuses_an_invalid_one_with_exit_2():
    r = run_gadp("cells", "check", "--json")
    assert r.returncode == 0, r.stderr
    assert [c["name"] for c in json.loads(r.stdout)["valid"]] == [
        "gen3-tabletop",
        "iiwa-tabletop",
        "panda-tabletop",
    ]
    bad = FIXTURES / "invalid-step-limit.yaml"
    r = run_gadp("cells", "check", "--json", str(bad))
    assert r.returncode == 2
    (refused,) = json.loads(r.stdout)["refused"]
    assert refused["field"] == "arm.limits.step_m"


@pytest.mark.slow  # builds the emulator
def test_the_shipped_cell_passes_its_check_and_a_wrong_home_tcp_is_named(tmp_path):
    from gadp_stack.sim.cell_check import check_cell

    rows = check_cell(default_cell())
    assert all(r.ok for r in rows), [r for r in rows if not r.ok]
    assert sum(r.quantity.startswith("reach ") for r in rows) == 5  # four region corners, the bin
    wrong = tmp_path / "cell.yaml"
    wrong.write_text(
        (CELL_DIR / "panda.yaml").read_text().replace("[0.4635, 0.0, 0.3062]", "[0.4635, 0.0, 0.2962]")
    )
    (home,) = [r for r in check_cell(load_cell(str(wrong))) if r.quantity.startswith("arm.home_tcp_m")]
    assert not home.ok and "0.3062" in home.measured
    r = run_gadp("sim", "check", "--cell", str(wrong))
    assert r.returncode == 1 and "MISMATCH" in r.stdout


@pytest.mark.slow  # starts `gadp sim`
def test_the_target_box_check_needs_a_cell():
    r = run_gadp("sim", "check", "--target-box", "G0")
    assert r.returncode == 2 and "--target-box" in r.stderr


def test_the_policy_certifies_with_the_cell_s_eps_safe_and_its_own_boxes(tmp_path):
    """`gadp eval` and the stack alike: a Sampler given a cell projects with that cell's eps_safe
    (not the checkpoint's) and the keep-out boxes it is handed, the cell's own among them."""
    import numpy as np

    from gadp_stack.core import GripperProfile
    from gadp_stack.paths import GRIPPER_DIR
    from gadp_stack.policy.policy import GADPPolicy, Sampler
    from tiny_policy import TINY

    text = (CELL_DIR / "panda.yaml").read_text().replace("eps_safe_m: 0.01", "eps_safe_m: 0.03")
    strict = CellProfile.from_yaml(text, "strict.yaml")
    g0 = GripperProfile.load(GRIPPER_DIR / "G0.yaml")
    sampler = Sampler(GADPPolicy(TINY), g0, cell=strict)
    start, down = np.array([0.5, -0.1, 0.06]), np.array([[0.0, 0.0, -0.02]] * 4)
    safe, _ = sampler.projector.project(start, down)
    lowest = start[2] + np.cumsum(safe[:, 2]) - g0.fingertip_below_tcp_m
    assert lowest.min() >= 0.03 - 1e-9
    fixture = CellProfile.load(FIXTURES / "valid-extra-keepout.yaml")
    boxed = Sampler(GADPPolicy(TINY), g0, keepout_boxes=fixture.keepout_boxes(), cell=fixture)
    over_the_bracket = np.array([0.25, 0.0, 0.1])  # the fixture's own box: x 0.2..0.3, top 2 cm
    safe, _ = boxed.projector.project(over_the_bracket, np.array([[0.0, 0.0, -0.03]] * 4))
    lowest = over_the_bracket[2] + np.cumsum(safe[:, 2]) - g0.fingertip_below_tcp_m
    assert lowest.min() >= 0.02 + 0.01 - 1e-9  # its top plus eps_safe
