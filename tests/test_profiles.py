"""Gripper profiles through the Python API: shipped files, fixtures, schema, typed errors."""

import json
import re

import jsonschema
import pytest
import yaml

from conftest import FIXTURES, expected_field
from gadp_stack.core import GadpError, GripperProfile, ProfileError
from gadp_stack.paths import GRIPPER_DIR, PROFILE_SCHEMA

SCHEMA = json.loads(PROFILE_SCHEMA.read_text())
VALID = sorted(FIXTURES.glob("valid-*.yaml"))
INVALID = sorted(FIXTURES.glob("invalid-*.yaml"))


def test_six_grippers_ship_with_the_documented_fields(profiles):
    assert sorted(profiles) == ["G0", "G1", "G2", "G3", "G4", "G5"]
    assert profiles["G5"].kind == "robotiq_2f85"
    assert profiles["G0"].kind == "fin_ray"
    for name, p in profiles.items():
        assert p.name == name
        assert p.min_width_m < p.max_width_m
        assert 0.0 <= p.fingertip_below_tcp_m < p.tcp_length_m


@pytest.mark.parametrize("path", sorted(GRIPPER_DIR.glob("*.yaml")) + VALID, ids=lambda p: p.name)
def test_valid_files_load_and_conform_to_the_committed_schema(path):
    GripperProfile.load(path)
    jsonschema.validate(yaml.safe_load(path.read_text()), SCHEMA)


@pytest.mark.parametrize("path", INVALID, ids=lambda p: p.name)
def test_invalid_fixtures_raise_profile_error_naming_the_field(path):
    field = expected_field(path)
    with pytest.raises(ProfileError) as info:
        GripperProfile.load(path)
    err = info.value
    assert isinstance(err, GadpError) and isinstance(err, ValueError)
    assert err.file == str(path)
    assert field in str(err)


def test_one_invalid_fixture_per_rule():
    fields = [expected_field(p) for p in INVALID]
    assert len(INVALID) >= 15
    assert len(set(INVALID)) == len(INVALID)
    assert {"tcp_length_m", "max_width_m", "min_width_m", "name", "kind"} <= set(fields)


def test_range_and_ordering_errors_carry_field_and_value():
    text = re.sub(r"(?m)^min_width_m: .*$", "min_width_m: 0.09", (GRIPPER_DIR / "G2.yaml").read_text())
    with pytest.raises(ProfileError) as info:
        GripperProfile.from_yaml(text, source="edited-G2.yaml")
    assert (info.value.file, info.value.field, info.value.value) == ("edited-G2.yaml", "min_width_m", "0.09")


def test_a_missing_file_names_the_path(tmp_path):
    missing = tmp_path / "G9.yaml"
    with pytest.raises(ProfileError, match="G9.yaml"):
        GripperProfile.load(missing)


def test_id_changes_with_content_not_with_comments(profiles):
    text = (GRIPPER_DIR / "G3.yaml").read_text()
    same = GripperProfile.from_yaml("# a comment\n" + text)
    other = GripperProfile.from_yaml(text.replace("tcp_length_m: 0.18", "tcp_length_m: 0.181"))
    assert same.id == profiles["G3"].id
    assert other.id != profiles["G3"].id
    assert json.loads(profiles["G3"].to_json())["tcp_length_m"] == 0.18
