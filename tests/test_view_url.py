"""`gadp view --web`: the address it prints is one a browser can open (tests/test_view_web.py opens
it in a real browser)."""

import argparse
from urllib.parse import quote

import pytest

from gadp_stack.cli.view import web_viewer_url


@pytest.mark.parametrize(
    "bind, host",
    [
        ("127.0.0.1", "127.0.0.1"),
        ("0.0.0.0", "127.0.0.1"),
        ("10.0.0.5", "10.0.0.5"),
        ("::", "[::1]"),
        ("::1", "[::1]"),
    ],
)
def test_the_printed_address_is_one_a_browser_can_open(bind, host):
    args = argparse.Namespace(bind=bind, port=9090, grpc_port=9877)
    url = web_viewer_url(args)
    proxy = quote(f"rerun+http://{host}:9877/proxy", safe="")
    assert url == f"http://{host}:9090/?url={proxy}"
