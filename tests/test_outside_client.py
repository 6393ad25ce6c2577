"""The outside client of the 10-minute traffic run (`tests/outside_client.py`): everything it sends
is refused by the bus schema, so its traffic can never be a command that runs."""

import random

import pytest

from gadp_stack.bus import messages as msg
from outside_client import hostile_payloads
from test_bus_messages import TEMPLATES


@pytest.mark.parametrize("seed", range(40))
def test_every_payload_of_the_outside_client_is_refused(seed):
    rng = random.Random(seed)
    kinds = set()
    for template in [*TEMPLATES, b"\x80"]:  # and the shortest message there is: an empty map
        for kind, payload in hostile_payloads(template, rng):
            kinds.add(kind)
            with pytest.raises(msg.SchemaError):
                msg.decode(payload, "outside")
    assert kinds == {"random-bytes", "truncated", "wrong-type", "other-version", "nan-array", "huge-array"}
