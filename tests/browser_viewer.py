"""Run by tests/test_view_web.py in a process of its own (a hang there is then killed by the test,
whatever Playwright's driver does): opens rerun's web viewer at URL in Debian's headless Chromium,
waits for the wasm app, and saves the recording the viewer holds (what its "save recording"
writes) to OUT.rrd as it grows, until it has stopped growing for a while or the time runs out.
Prints one JSON line: how many snapshots it saved, the viewer's last refusal, whether it panicked,
and the page's errors.

Usage: python browser_viewer.py URL OUT.rrd APP_START_TIMEOUT_S RECEIVE_TIMEOUT_S"""

import json
import shutil
import sys
import time
from pathlib import Path

from playwright.sync_api import Error as PlaywrightError
from playwright.sync_api import sync_playwright

SETTLED_S = 2.0  # the recording held this long unchanged is all the viewer will receive
POLL_S = 0.5


def main(url: str, out: Path, app_timeout_s: float, receive_timeout_s: float) -> None:
    chromium = shutil.which("chromium")
    if chromium is None:
        sys.exit("no `chromium` on PATH: run scripts/setup.sh, which installs Debian's chromium")
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=chromium)
        page = browser.new_page()
        page_errors: list[str] = []
        page.on("pageerror", lambda e: page_errors.append(str(e)))
        page.goto(url)
        # The viewer's index.html sets window._handle once the wasm app has started.
        page.wait_for_function("window._handle !== undefined", timeout=app_timeout_s * 1000)
        snapshots, size, last_refusal = 0, 0, None
        changed = time.monotonic()
        deadline = changed + receive_timeout_s
        while time.monotonic() < deadline and not (size and time.monotonic() - changed > SETTLED_S):
            try:
                held = bytes(page.evaluate("Array.from(window._handle.save_recording())"))
            except PlaywrightError as e:
                last_refusal = e.message  # no recording in the viewer yet
            else:
                if len(held) != size:
                    out.write_bytes(held)
                    snapshots, size, changed = snapshots + 1, len(held), time.monotonic()
            time.sleep(POLL_S)
        panicked = page.evaluate("window._handle.has_panicked()")
        browser.close()
    report = {"snapshots": snapshots, "last_refusal": last_refusal, "panicked": panicked}
    print(json.dumps({**report, "page_errors": page_errors}), flush=True)


if __name__ == "__main__":
    main(sys.argv[1], Path(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]))
