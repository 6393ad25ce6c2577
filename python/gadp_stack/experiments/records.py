"""The evaluation records on disk and their schema version. `gadp eval` writes `protocol.json`
(the protocol alone, which a resumed run must match), `episodes.jsonl` (one episode a line, as
they finish) and `episodes.json` (the protocol and every episode in job order). The protocol and
`episodes.json` carry `schema_version`; a reader upgrades what it knows and refuses the rest.

Version 1 is every record written before the version was recorded. Its keys were added one by one
as options appeared, so a missing key meant the option did not exist yet: `V1_ABSENT_KEYS` says
what each missing key stood for, and the upgrade writes it out, so that no reader guesses.
Version 3 names the cell (`configs/cells/`); versions 1 and 2 ran in the one cell there was,
the Panda cell, while it was code (`V2_ABSENT_KEYS`). Version 4 adds each episode's
`grasp_height_m` (`cell.EpisodeOutcome`); episodes of earlier versions lack it, and a reader
takes a missing one as not recorded (`report.grasp_heights`). Version 5 adds the protocol's
`grasp_descent` (`--grasp-descent`), which did not exist before (`V4_ABSENT_KEYS`); version 6 its
`left_out` cells (a jaw too narrow for an object), of which there were none before: every object
then fitted every jaw (`V5_ABSENT_KEYS`); version 7 its `held_width_cap_m` (`--cap-held-width`;
None when off), which did not exist before (`V6_ABSENT_KEYS`); version 8 its `obstacles`
(`--obstacle`), of which there were none before (`V7_ABSENT_KEYS`)."""

from __future__ import annotations

import json
from pathlib import Path

SCHEMA_VERSION = 8
# Version 1's missing keys and what they stood for when it was written (the option's default).
V1_ABSENT_KEYS = {
    "method": "ours",  # before the baselines, every checkpoint was ours
    "split": "test",  # before the validation seeds, every evaluation was on evaluation seeds
    "table_height_error_m": 0.0,
    "fingertip_reach_error_m": 0.0,
    "extended_mapping": False,
    "projection_steps_override": None,  # before the option, the checkpoint's steps ran
    "align_jaw": False,
    "device": "unrecorded",  # where the networks ran was not written down
}
# Version 2's missing keys: the cell, which was code then (no content id to record).
V2_ABSENT_KEYS = {"cell": "panda-tabletop", "cell_id": "unrecorded"}
# Version 4's missing keys: options added since, at the value every earlier run had.
V4_ABSENT_KEYS = {"grasp_descent": False}
V5_ABSENT_KEYS = {"left_out": []}
V6_ABSENT_KEYS = {"held_width_cap_m": None}
V7_ABSENT_KEYS = {"obstacles": []}
PROTOCOL_FILE = "protocol.json"
EPISODE_LOG_FILE = "episodes.jsonl"
EPISODES_FILE = "episodes.json"


class RecordVersionError(ValueError):
    """A record of a schema version this code does not know (names the file and the version)."""


def upgraded_protocol(protocol: dict, source: str) -> dict:
    """`protocol` as version `SCHEMA_VERSION` says it; refused when its version is unknown."""
    version = protocol.get("schema_version", 1)
    if version == 1:
        return {
            **V1_ABSENT_KEYS,
            **V2_ABSENT_KEYS,
            **V4_ABSENT_KEYS,
            **V5_ABSENT_KEYS,
            **V6_ABSENT_KEYS,
            **V7_ABSENT_KEYS,
            **protocol,
            "schema_version": SCHEMA_VERSION,
        }
    later = {**V6_ABSENT_KEYS, **V7_ABSENT_KEYS}
    if version == 2:
        absent = {**V2_ABSENT_KEYS, **V4_ABSENT_KEYS, **V5_ABSENT_KEYS, **later}
        return {**absent, **protocol, "schema_version": SCHEMA_VERSION}
    if version in (3, 4):  # version 3's episodes lack `grasp_height_m` too
        absent = {**V4_ABSENT_KEYS, **V5_ABSENT_KEYS, **later}
        return {**absent, **protocol, "schema_version": SCHEMA_VERSION}
    if version == 5:
        return {**V5_ABSENT_KEYS, **later, **protocol, "schema_version": SCHEMA_VERSION}
    if version == 6:
        return {**later, **protocol, "schema_version": SCHEMA_VERSION}
    if version == 7:
        return {**V7_ABSENT_KEYS, **protocol, "schema_version": SCHEMA_VERSION}
    if version == SCHEMA_VERSION:
        return protocol
    raise RecordVersionError(
        f"{source}: schema_version {version!r}; this gadp reads versions 1..{SCHEMA_VERSION} "
        "(a record from a newer gadp: read it with that version)"
    )


def read_protocol(folder: Path) -> dict | None:
    """The protocol saved in an evaluation folder, upgraded; None when there is none yet."""
    path = folder / PROTOCOL_FILE
    if not path.exists():
        return None
    try:
        saved = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise RecordError(f"{path}: not a protocol record ({e})") from e
    if not isinstance(saved, dict):
        raise RecordError(f"{path}: not a protocol record (a JSON {type(saved).__name__})")
    return upgraded_protocol(saved, str(path))


class RecordError(ValueError):
    """A record that cannot be read (names the file and line)."""


def read_episode_log(folder: Path) -> dict[tuple[str, str, int], dict]:
    """The episodes already run, by `(job gripper, object, seed)`, from the folder's log. A last
    line cut short (the run was killed while writing it) is dropped: that episode runs again."""
    path = folder / EPISODE_LOG_FILE
    done = {}
    if not path.exists():
        return done
    lines = path.read_text().splitlines()
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            e = json.loads(line)
            done[(e["job_gripper"], e["object"], e["seed"])] = e
        except (json.JSONDecodeError, KeyError, TypeError) as error:
            if number == len(lines) and not path.read_bytes().endswith(b"\n"):
                break
            raise RecordError(f"{path}:{number}: not an episode record ({error})") from error
    return done


def read_episodes(path: Path) -> tuple[dict, list[dict]]:
    """`(protocol, episodes)` of an `episodes.json`, its protocol upgraded; refused when the file's
    version is unknown. Raises KeyError or TypeError for a file of another shape."""
    saved = json.loads(path.read_text())
    version = saved.get("schema_version", 1)
    if version not in range(1, SCHEMA_VERSION + 1):
        raise RecordVersionError(f"{path}: schema_version {version!r}; this gadp reads 1..{SCHEMA_VERSION}")
    return upgraded_protocol(saved["protocol"], str(path)), saved["episodes"]


def write_episodes(path: Path, protocol: dict, episodes: list[dict]) -> None:
    document = {"schema_version": SCHEMA_VERSION, "protocol": protocol, "episodes": episodes}
    path.write_text(json.dumps(document, indent=1))
