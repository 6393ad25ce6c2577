"""Launch profiles through the Python API: shipped files, fixtures, schema, typed errors."""

import copy
import json
import tempfile
import types
import typing
from pathlib import Path

import jsonschema
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

from gadp_stack.paths import GRIPPER_DIR, LAUNCH_SCHEMA, PROFILE_DIR, REPO_ROOT
from gadp_stack.sim.scene import SceneConfig
from gadp_stack.stack.profile import (
    LaunchProfile,
    LaunchProfileError,
    check_stack_checkpoint,
    json_schema,
    load_profile,
)

FIXTURES = REPO_ROOT / "tests" / "fixtures" / "profiles"
VALID = sorted(FIXTURES.glob("valid-*.yaml"))
INVALID = sorted(FIXTURES.glob("invalid-*.yaml"))
SHIPPED = sorted(PROFILE_DIR.glob("*.yaml"))
SCHEMA = json.loads(LAUNCH_SCHEMA.read_text())

# Invalid fixtures the JSON schema alone refuses; the others break rules only load_profile checks
# (files on disk, cross-field rules) and so conform to the schema.
SCHEMA_VIOLATIONS = {
    "invalid-unknown-top-level-key.yaml",
    "invalid-constraints-block.yaml",  # an unknown key to the schema; load_profile says where it went
    "invalid-unknown-nested-key.yaml",
    "invalid-unknown-zenoh-key.yaml",
    "invalid-wrong-type.yaml",
    "invalid-out-of-range.yaml",
    "invalid-tiny-message-limit.yaml",
    "invalid-bad-enum.yaml",
    "invalid-missing-checkpoint-key.yaml",
    "invalid-version.yaml",
    "invalid-namespace-slash.yaml",
    "invalid-not-a-mapping.yaml",
    "invalid-extended-mapping-type.yaml",
}


def _header(path: Path, tag: str) -> str | None:
    """The value of a `# tag: value` line in the fixture's leading comment block."""
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            return None
        if line.startswith(f"# {tag}: "):
            return line.removeprefix(f"# {tag}: ")
    return None


# Refused by the checkpoint check, which runs where the checkpoint is read (`gadp run` before any
# node starts, the policy node), not by load_profile, which the operator commands run.
CHECKPOINT_RULES = {"invalid-baseline-checkpoint.yaml"}


def checked(path: Path, **options):
    """What `gadp run` checks before it starts the policy's host: the profile, then its checkpoint."""
    profile = load_profile(path, **options)
    check_stack_checkpoint(profile)
    return profile


def expected_key(path: Path) -> str:
    """The key an invalid fixture must be refused for (its first line, `# expect-key:`)."""
    first = path.read_text().splitlines()[0]
    assert first.startswith("# expect-key: "), f"{path} lacks its header"
    return first.removeprefix("# expect-key: ")


@pytest.mark.parametrize("path", SHIPPED + VALID, ids=lambda p: p.name)
def test_valid_profiles_load(path):
    resolved = load_profile(path)
    assert resolved.source == path.resolve()
    assert (
        resolved.gripper_path.is_file()
        and resolved.checkpoint_path.is_file()
        and resolved.ggcnn_path.is_file()
    )
    assert resolved.spec.hosts() and all(h in resolved.spec.zenoh for h in resolved.spec.hosts())


@pytest.mark.parametrize("path", SHIPPED + VALID, ids=lambda p: p.name)
def test_valid_profiles_conform_to_the_committed_schema(path):
    jsonschema.validate(yaml.safe_load(path.read_text()), SCHEMA)


def test_the_fixtures_cover_what_they_claim():
    full = load_profile(FIXTURES / "valid-full.yaml").spec
    assert full.hosts() == ["gpu", "local"] and full.nodes_on("gpu") == ["policy"]
    assert not full.node("recorder").enabled and full.zenoh["local"].auth is not None
    g3 = load_profile(FIXTURES / "valid-g3-path-always.yaml")
    assert g3.gripper_path == GRIPPER_DIR / "G3.yaml"
    assert {
        g3.spec.node(n).restart.policy for n in ("sim", "perception", "policy", "controller", "recorder")
    } == {"always"}
    minimal = load_profile(FIXTURES / "valid-minimal.yaml").spec
    assert minimal.model_dump(exclude={"name", "gripper", "checkpoint", "ggcnn"}) == LaunchProfile(
        name="x", gripper="x", checkpoint="x", ggcnn="x"
    ).model_dump(exclude={"name", "gripper", "checkpoint", "ggcnn"})


@pytest.mark.parametrize("path", INVALID, ids=lambda p: p.name)
def test_invalid_fixtures_raise_launch_profile_error_naming_the_key(path):
    key = expected_key(path)
    with pytest.raises(LaunchProfileError) as info:
        checked(path)
    err = info.value
    assert isinstance(err, ValueError)
    assert err.file == str(path) and path.name in str(err)
    assert err.key == key or err.key.startswith(key + "."), f"{path.name}: key {err.key!r}, expected {key!r}"
    assert f": {err.key}: " in str(err)
    message = _header(path, "expect-message")
    if message is not None:
        assert message in str(err)


@pytest.mark.parametrize("path", INVALID, ids=lambda p: p.name)
def test_load_profile_refuses_every_invalid_fixture_but_the_checkpoint_rules(path):
    if path.name in CHECKPOINT_RULES:
        profile = load_profile(path)  # the checkpoint is read where it is loaded, not here
        assert profile.checkpoint_path.is_file()
    else:
        with pytest.raises(LaunchProfileError):
            load_profile(path)


def test_valid_profiles_pass_the_checkpoint_check():
    for path in SHIPPED + VALID:
        check_stack_checkpoint(load_profile(path))


def test_the_checkpoint_check_names_an_unreadable_checkpoint(tmp_path):
    (tmp_path / "junk.safetensors").write_bytes(b"not a checkpoint")
    raw = yaml.safe_load((FIXTURES / "valid-minimal.yaml").read_text())
    raw["checkpoint"] = "junk.safetensors"
    raw["ggcnn"] = str(REPO_ROOT / "models" / "ggcnn" / "ggcnn.safetensors")
    (tmp_path / "junk.yaml").write_text(yaml.safe_dump(raw))
    profile = load_profile(tmp_path / "junk.yaml")
    with pytest.raises(LaunchProfileError, match="unreadable policy checkpoint") as info:
        check_stack_checkpoint(profile)
    assert info.value.key == "checkpoint" and info.value.value == "junk.safetensors"
    assert info.value.file == str(tmp_path / "junk.yaml")


def test_one_invalid_fixture_per_rule():
    keys = [expected_key(p) for p in INVALID]
    assert len(INVALID) >= 15
    assert {
        "checkpoint",
        "gripper",
        "rates",
        "version",
        "namespace",
        "<root>",
        "processes.policy.restrat",
        "rates.controller_hz",
        "scheduler.execution_offset_s",
        "processes.sim.restart.policy",
    } <= set(keys)
    assert SCHEMA_VIOLATIONS <= {p.name for p in INVALID}


@pytest.mark.parametrize("path", INVALID, ids=lambda p: p.name)
def test_schema_refuses_exactly_the_pure_schema_violations(path):
    data = yaml.safe_load(path.read_text())
    if path.name in SCHEMA_VIOLATIONS:
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(data, SCHEMA)
    else:
        jsonschema.validate(data, SCHEMA)


def test_committed_schema_is_current():
    assert SCHEMA == json_schema(), "stale: run `gadp launch-schema --write`"


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_the_stack_s_safety_set_is_its_cell_s_the_one_the_emulator_builds(path):
    """No second copy: the keep-out boxes and eps_safe the stack's nodes use are the cell's, the
    bin the emulator builds first."""
    resolved = load_profile(path)
    scene = SceneConfig(cell=resolved.cell)
    assert resolved.keepout_boxes_m()[: len(scene.bin_keepout_boxes())] == scene.bin_keepout_boxes()
    assert resolved.eps_safe_m == scene.spec.safety.eps_safe_m


def test_gripper_override_resolves_a_shipped_name():
    for path in [SHIPPED[0], FIXTURES / "valid-minimal.yaml"]:
        resolved = load_profile(path, gripper_override="G3")
        assert resolved.gripper_path == GRIPPER_DIR / "G3.yaml"


def test_an_unknown_gripper_override_names_the_flag():
    path = FIXTURES / "valid-minimal.yaml"
    with pytest.raises(LaunchProfileError) as info:
        load_profile(path, gripper_override="G99")
    assert info.value.key == "--gripper" and info.value.value == "G99" and path.name in str(info.value)


def test_namespace_override_applies_and_is_validated():
    path = SHIPPED[0]
    assert load_profile(path, namespace="second_stack-2").spec.namespace == "second_stack-2"
    assert load_profile(path).spec.namespace == yaml.safe_load(path.read_text())["namespace"]
    for bad in ("a/b", "", "with space"):
        with pytest.raises(LaunchProfileError) as info:
            load_profile(path, namespace=bad)
        assert info.value.key == "namespace" and info.value.value == bad


# --- unknown keys at any depth ---------------------------------------------------------------


def _submodel(annotation) -> tuple[str, type[BaseModel]] | None:
    """('model', M) for a nested model field, ('mapping', M) for dict[str, M], ('optional', M)
    for M | None; None for leaves and free-form mappings."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return "model", annotation
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is dict and len(args) == 2 and isinstance(args[1], type) and issubclass(args[1], BaseModel):
        return "mapping", args[1]
    if origin in (typing.Union, types.UnionType):
        models = [a for a in args if isinstance(a, type) and issubclass(a, BaseModel)]
        if len(models) == 1:
            return "optional", models[0]
    return None


def _levels(model: type[BaseModel], data: dict, path: tuple = ()) -> list[tuple[tuple, type[BaseModel]]]:
    """Every mapping in a profile that is validated as a model, present in `data` or creatable
    there empty (models without required keys), with its path."""
    out = [(path, model)]
    for name, field in model.model_fields.items():
        sub = _submodel(field.annotation)
        if sub is None:
            continue
        kind, cls = sub
        given = data.get(name)
        if kind == "mapping":
            hosts = given if isinstance(given, dict) else {"local": {}}
            for host, value in hosts.items():
                out += _levels(cls, value if isinstance(value, dict) else {}, path + (name, host))
        elif isinstance(given, dict):
            out += _levels(cls, given, path + (name,))
        elif (
            given is None and kind == "model" and not any(f.is_required() for f in cls.model_fields.values())
        ):
            out += _levels(cls, {}, path + (name,))
    return out


BASES = {p.name: yaml.safe_load(p.read_text()) for p in SHIPPED + VALID}
LEVELS = {name: _levels(LaunchProfile, data) for name, data in BASES.items()}

values = (
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats(allow_nan=False)
    | st.text("abcxyz019 _-", max_size=8)
    | st.lists(st.integers(), max_size=3)
)
key_names = st.text(st.characters(exclude_categories=("Cc", "Cs", "Zl", "Zp")), min_size=1, max_size=24)


def _insert(data: dict, path: tuple, key: str, value) -> dict:
    data = copy.deepcopy(data)
    node = data
    for part in path:
        if part == "zenoh" and "zenoh" not in node:
            node["zenoh"] = {}
        node = node.setdefault(part, {})
    node[key] = value
    return data


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_an_unknown_key_at_any_depth_is_named(data):
    base = data.draw(st.sampled_from(sorted(BASES)), label="base")
    path, model = data.draw(st.sampled_from(LEVELS[base]), label="level")
    key = data.draw(key_names.filter(lambda k: k not in model.model_fields), label="key")
    profile = _insert(BASES[base], path, key, data.draw(values, label="value"))
    with tempfile.TemporaryDirectory() as tmp:
        file = Path(tmp) / "profile.yaml"
        file.write_text(yaml.safe_dump(profile, allow_unicode=True))
        assert yaml.safe_load(file.read_text()) == profile  # the YAML round trip is not what is tested
        with pytest.raises(LaunchProfileError) as info:
            load_profile(file)
    assert info.value.key == ".".join(path + (key,))
    assert info.value.file == str(file) and "Extra inputs are not permitted" in str(info.value)


def test_a_refused_gripper_override_names_the_flag():
    bad = (REPO_ROOT / "tests" / "fixtures" / "grippers" / "invalid-kind.yaml").resolve()
    with pytest.raises(LaunchProfileError) as info:
        load_profile(FIXTURES / "valid-minimal.yaml", gripper_override=str(bad))
    assert info.value.key == "--gripper" and "refused gripper profile" in str(info.value)


def test_the_extended_mapping_is_refused_for_a_checkpoint_without_the_mapping(tmp_path):
    """A G* checkpoint trained with the gripper mapping off has no mapping to extend."""
    import dataclasses

    from gadp_stack.policy.checkpoint import save_policy
    from gadp_stack.policy.policy import GADPPolicy
    from tiny_policy import TINY

    unmapped = dataclasses.replace(TINY, use_mapping=False)
    save_policy(GADPPolicy(unmapped), tmp_path / "unmapped.safetensors", {"training_data": []})
    raw = {
        "name": "unmapped",
        "gripper": "G0",
        "checkpoint": "unmapped.safetensors",
        "ggcnn": str(REPO_ROOT / "models" / "ggcnn" / "ggcnn.safetensors"),
    }
    (tmp_path / "paper.yaml").write_text(yaml.safe_dump({**raw, "mapping": {"extended": False}}))
    assert not load_profile(tmp_path / "paper.yaml").spec.mapping.extended
    (tmp_path / "default.yaml").write_text(yaml.safe_dump(raw))  # the default extends the mapping
    default = load_profile(tmp_path / "default.yaml")  # the checkpoint is checked where it is read
    with pytest.raises(
        LaunchProfileError, match="mapping.extended: the checkpoint runs without the gripper mapping"
    ):
        check_stack_checkpoint(default)
    # The policy node checks the config of the policy it loaded, without reading the file again.
    with pytest.raises(LaunchProfileError, match="mapping.extended"):
        check_stack_checkpoint(default, unmapped)
    check_stack_checkpoint(load_profile(tmp_path / "paper.yaml"), unmapped)


def test_the_held_width_cap_needs_training_objects_in_the_checkpoint_s_record(tmp_path):
    """`mapping.cap_held_width` takes the cap from the record's training objects: a record without
    them is refused naming the key, where the checkpoint is read; the shipped one caps at 5 cm."""
    from gadp_stack.policy.checkpoint import save_policy
    from gadp_stack.policy.held_width import held_width_cap_m
    from gadp_stack.policy.policy import GADPPolicy
    from tiny_policy import TINY

    save_policy(GADPPolicy(TINY), tmp_path / "bare.safetensors", {"training_data": []})
    raw = {
        "name": "capped",
        "gripper": "G0",
        "ggcnn": str(REPO_ROOT / "models" / "ggcnn" / "ggcnn.safetensors"),
        "mapping": {"cap_held_width": True},
    }
    (tmp_path / "bare.yaml").write_text(yaml.safe_dump({**raw, "checkpoint": "bare.safetensors"}))
    with pytest.raises(LaunchProfileError, match="lists no training object") as info:
        check_stack_checkpoint(load_profile(tmp_path / "bare.yaml"))
    assert info.value.key == "mapping.cap_held_width"
    shipped = str(REPO_ROOT / "models" / "policy" / "cpu.safetensors")
    (tmp_path / "shipped.yaml").write_text(yaml.safe_dump({**raw, "checkpoint": shipped}))
    profile = load_profile(tmp_path / "shipped.yaml")
    check_stack_checkpoint(profile)
    assert held_width_cap_m(profile.checkpoint_path) == pytest.approx(0.05)


def test_the_shipped_profiles_run_the_extended_mapping_as_gadp_eval_does():
    for name in ("sim.yaml", "multihost.yaml"):
        assert load_profile(REPO_ROOT / "configs" / "profiles" / name).spec.mapping.extended
