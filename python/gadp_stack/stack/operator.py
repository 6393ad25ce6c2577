"""Operator commands on a running stack (a gripper swap, run-time obstacles), as any outside Zenoh
client would send them."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from gadp_stack.bus import messages as msg
from gadp_stack.bus.keys import Keys
from gadp_stack.bus.session import open_session, query_until_answered
from gadp_stack.core import GripperProfile, ProfileError
from gadp_stack.paths import gripper_profile_path
from gadp_stack.stack.profile import LaunchProfileError, load_profile


def set_gripper(
    name_or_path: str,
    profile_path: Path,
    host: str | None,
    namespace: str | None,
    timeout_s: float,
    defer: bool = True,
) -> int:
    """`gadp gripper set`: validates locally, asks the controller, then waits for the first chunk
    planned for the new gripper. Exit 0 swapped, 2 refused, 1 no answer."""
    path = gripper_profile_path(name_or_path)
    try:
        text = path.read_text()
        new = GripperProfile.from_yaml(text, str(path))
        launch = load_profile(profile_path, namespace=namespace)
    except OSError as e:
        _say(f"refused {path}: cannot read: {e.strerror}")
        return 2
    except (ProfileError, LaunchProfileError) as e:
        _say(f"refused {e}")
        return 2
    spec = launch.spec
    keys = Keys(spec.namespace)
    session = open_session(spec.zenoh[host or spec.hosts()[0]])
    first_chunk: list[float] = []
    # No pause for the declaration to spread: it leaves before the request, and the first chunk for
    # the new gripper comes only after the request reached the controller, the swap was mounted and
    # the policy planned a chunk for it (an inference) - a longer way than the declaration's hop.
    session.declare_subscriber(keys.chunk, lambda s: _first_for(s, new.id, first_chunk))
    try:
        t0 = time.monotonic()
        req = msg.to_json(msg.GripperRequest(profile_yaml=text, source=str(path), defer=defer))
        # Mounting a profile is idempotent, so a controller restarting mid-request is asked again.
        code, answer = _ask_controller(session, keys.gripper_set, req, msg.GripperSwapped, timeout_s)
        if answer is None:
            return code
        mounted_s = time.monotonic() - t0
        deadline = time.monotonic() + timeout_s
        while not first_chunk and time.monotonic() < deadline:
            time.sleep(0.005)
        print(swap_report(answer, mounted_s, first_chunk[0] - t0 if first_chunk else None))
        return 0
    finally:
        session.close()


def set_obstacles(
    request: msg.ObstacleRequest,
    profile_path: Path,
    host: str | None,
    namespace: str | None,
    timeout_s: float,
) -> int:
    """`gadp obstacles add|remove|clear`: asks the controller, which checks the box and answers
    with the obstacles it now holds. Exit 0 held, 2 refused, 1 no answer."""
    try:
        launch = load_profile(profile_path, namespace=namespace)
    except LaunchProfileError as e:
        _say(f"refused {e}")
        return 2
    spec = launch.spec
    keys = Keys(spec.namespace)
    session = open_session(spec.zenoh[host or spec.hosts()[0]])
    try:
        # Asked again while no controller answers (one restarting has no queryable for a second); an
        # add or a clear twice leaves the same obstacles, a remove twice is refused the second time.
        code, held = _ask_controller(
            session, keys.obstacles_set, msg.to_json(request), msg.ObstaclesHeld, timeout_s
        )
        if held is None:
            return code
        print(f"obstacles held (revision {held.revision}): {', '.join(held.names) or 'none'}")
        return 0
    finally:
        session.close()


def _ask_controller(session, key: str, payload: bytes, answer_type: type, timeout_s: float):
    """The controller's answer to a query on `key`, asked again while none answers: `(0, answer)`,
    or `(2, None)` refused and `(1, None)` no answer, each said on stderr."""
    replies = query_until_answered(session, key, payload, timeout_s)
    if not replies:
        _say(f"no controller answered on {key} within {timeout_s} s")
        return 1, None
    r = replies[0]
    if r.ok is None:
        _say(f"refused {r.err.payload.to_string()}")
        return 2, None
    return 0, msg.from_json(r.ok.payload.to_bytes(), answer_type, key)


def swap_report(answer: msg.GripperSwapped, mounted_s: float, first_chunk_s: float | None) -> str:
    """The line a swap ends with; times from the request (`gadp bench operator` reads them)."""
    chunk = (
        "no chunk for it yet" if first_chunk_s is None else f"first chunk for it after {first_chunk_s:.3f} s"
    )
    return (
        f"mounted {answer.name} ({answer.profile_id}) after {mounted_s:.3f} s "
        f"(waited {answer.boundary_wait_s:.3f} s "
        f"for the {answer.boundary.replace('_', ' ')}, swap {answer.swap_s:.3f} s), {chunk}"
    )


def _say(line: str) -> None:
    # Plain stderr: an operator command stays light (no terminal library to import).
    print(line, file=sys.stderr)


def _first_for(sample, profile_id: str, out: list[float]) -> None:
    if out:
        return
    header = msg.peek_header(sample.payload.to_bytes(), msg.ActionChunk)
    if header is not None and header.profile_id == profile_id:
        out.append(time.monotonic())
