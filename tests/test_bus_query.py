"""A query to a node that is restarting is asked again until it answers, within the caller's timeout
(real Zenoh: one isolated peer session, whose queries reach its own queryables)."""

import threading
import time

import pytest

from gadp_stack.bus.session import QUERY_RETRY_S, open_session, query_until_answered
from gadp_stack.bus.settings import ZenohSettings

KEY = "test/query/restarting"


@pytest.fixture
def session():
    s = open_session(ZenohSettings(multicast_scouting=False))
    yield s
    s.close()


def test_a_queryable_declared_late_is_asked_again_and_answers(session):
    asked = []

    def declare_later():
        time.sleep(3 * QUERY_RETRY_S)  # the node comes back after its restart
        session.declare_queryable(
            KEY, lambda q: (asked.append(q.payload.to_bytes()), q.reply(KEY, b"mounted"))
        )

    threading.Thread(target=declare_later, daemon=True).start()
    t0 = time.monotonic()
    replies = query_until_answered(session, KEY, b"swap", timeout_s=10.0)
    assert [r.ok.payload.to_bytes() for r in replies] == [b"mounted"]
    assert asked == [b"swap"]  # asked again only while nobody answered: once answered, once asked
    assert 3 * QUERY_RETRY_S <= time.monotonic() - t0 < 10.0


def test_nobody_answering_gives_no_reply_after_the_timeout_not_before(session):
    t0 = time.monotonic()
    assert query_until_answered(session, KEY + "/nobody", b"swap", timeout_s=1.0) == []
    assert 1.0 <= time.monotonic() - t0 < 3.0
