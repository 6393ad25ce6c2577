"""The Zenoh configuration every node's session opens with, as Zenoh itself reads it back."""

import json

import zenoh

from gadp_stack.bus.session import zenoh_config_dict
from gadp_stack.bus.settings import ZenohSettings


def test_sessions_keep_messages_out_of_shared_memory():
    """Zenoh's default shared-memory pools outlive a restarted publisher in every subscriber (about
    19 MB a perception restart in the policy and the recorder, README "Endurance"): they are off."""
    assert json.loads(zenoh.Config().get_json("transport/shared_memory/enabled")) is True  # the default
    config = zenoh.Config.from_json5(json.dumps(zenoh_config_dict(ZenohSettings())))
    assert json.loads(config.get_json("transport/shared_memory/enabled")) is False
