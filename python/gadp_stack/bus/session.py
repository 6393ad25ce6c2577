"""Zenoh sessions from a launch profile's per-host settings. No transport of our own: peers on
loopback by default, endpoints, usrpwd authentication and access control are Zenoh's."""

from __future__ import annotations

import json
import os
import time

import zenoh

from gadp_stack.bus.settings import ZenohSettings

# Reconnect a lost link quickly: first retry after 250 ms, then at most every second.
RETRY_FIRST_MS = 250
RETRY_MAX_MS = 1000
KEEP_ALIVES_PER_LEASE = 4  # Zenoh's default ratio: a peer is declared gone after lease_ms of silence
# A query that no queryable matches returns at once with no reply: a node being restarted by its
# supervisor (a second or more, its restart backoff growing) has none declared. Ask again this
# often until the caller's timeout.
QUERY_RETRY_S = 0.2
# Zenoh 1.x by default carries every local message over 3 KB through a 16 MiB shared-memory pool
# of the publishing process, and a subscriber keeps the pool of a publisher that has died: each
# restart of the perception node grew the policy and the recorder by about 19 MB that stayed
# (README, "Endurance"). At this stack's rates (a frame of about 100 kB at 5 Hz) loopback TCP costs
# little, so the shared memory is off.
SHARED_MEMORY = False


class BusConfigError(ValueError):
    """A Zenoh setting that cannot be turned into a session (names the setting)."""


def zenoh_config_dict(z: ZenohSettings) -> dict:
    conf: dict = {
        "mode": z.mode,
        "scouting": {"multicast": {"enabled": z.multicast_scouting}},
        "transport": {
            "link": {"tx": {"lease": z.lease_ms, "keep_alive": KEEP_ALIVES_PER_LEASE}},
            "shared_memory": {"enabled": SHARED_MEMORY},
        },
    }
    if z.listen:
        conf["listen"] = {"endpoints": list(z.listen)}
    if z.connect:
        # Keep retrying a lost or not-yet-started peer instead of failing: links come back.
        conf["connect"] = {
            "endpoints": list(z.connect),
            "timeout_ms": -1,
            "exit_on_failure": False,
            "retry": {
                "period_init_ms": RETRY_FIRST_MS,
                "period_max_ms": RETRY_MAX_MS,
                "period_increase_factor": 2,
            },
        }
    if z.auth is not None:
        usrpwd: dict = {}
        if z.auth.user is not None:
            password = os.environ.get(z.auth.password_env)
            if password is None:
                raise BusConfigError(
                    f"zenoh auth.password_env: environment variable {z.auth.password_env} is not set"
                )
            usrpwd.update(user=z.auth.user, password=password)
        if z.auth.dictionary_file:
            dictionary = os.path.expandvars(z.auth.dictionary_file)
            if not os.path.isfile(dictionary):
                raise BusConfigError(
                    f"zenoh auth.dictionary_file: {z.auth.dictionary_file} -> {dictionary} is not a file"
                )
            usrpwd["dictionary_file"] = dictionary
        conf["transport"]["auth"] = {"usrpwd": usrpwd}
    if z.access_control is not None:
        conf["access_control"] = z.access_control
    return conf


def open_session(z: ZenohSettings) -> zenoh.Session:
    try:
        config = zenoh.Config.from_json5(json.dumps(zenoh_config_dict(z)))
    except Exception as e:  # zenoh raises its own ZError for a config it refuses
        raise BusConfigError(f"zenoh settings refused by Zenoh: {e}") from e
    return zenoh.open(config)


def query_until_answered(session: zenoh.Session, key: str, payload: bytes, timeout_s: float) -> list:
    """The replies to a query on `key`, asked again while nobody answers (a node restarting, or
    not yet up) until `timeout_s` has passed. Only for idempotent requests: a node that died
    after acting on the first ask and before replying gets the same request again."""
    deadline = time.monotonic() + timeout_s
    while True:
        replies = list(session.get(key, payload=payload, timeout=max(deadline - time.monotonic(), 0.001)))
        remaining = deadline - time.monotonic()
        if replies or remaining <= 0:
            return replies
        time.sleep(min(QUERY_RETRY_S, remaining))  # the last ask comes at the deadline
