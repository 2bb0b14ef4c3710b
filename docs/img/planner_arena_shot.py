"""A screenshot of Planner Arena's "Overall performance" page once its plot has rendered.

    python docs/img/planner_arena_shot.py OUT.png [--url http://127.0.0.1:8888/] [--family NAME]
        [--attribute time] [--log-y] [--timeout 120]

Starts headless Chromium (``/usr/bin/chromium``, Debian's package) with a DevTools port, opens the
page, selects the family (experiment), the attribute and every planner, then waits until the
plot's image has loaded with those choices and the app is no longer busy (a fixed sleep catches
Shiny's loading spinners instead), and writes a PNG of the page. Needs the ``websockets`` package,
which Planner Arena's server (shiny) requires: run it with that environment's Python.
A plot that never renders is an error naming the likely cause: see the server's log.
"""

from __future__ import annotations

import argparse
import base64
import itertools
import json
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

from websockets.sync.client import ClientConnection, connect

PLOT = "#performance-plot"
READY = f"""(() => {{
  const img = document.querySelector('{PLOT} img');
  const busy = document.documentElement.classList.contains('shiny-busy')
    || document.querySelector('{PLOT}').classList.contains('recalculating');
  const loaded = img && img.complete && img.naturalWidth > 0;
  return loaded && !busy ? img.src.length + ':' + img.src.slice(-64) : '';
}})()"""


def choose(family: str | None, attribute: str, log_y: bool) -> str:
    """JavaScript that sets the inputs (jQuery 'change' events, as a user's clicks send them)."""
    steps = []
    if family:
        steps.append(f"$('#performance-problem').val({json.dumps(family)}).trigger('change');")
    steps.append(f"$('#performance-attribute').val({json.dumps(attribute)}).trigger('change');")
    steps.append("$('input[name=\"performance-planners\"]').prop('checked', true).trigger('change');")
    if log_y:
        steps.append("$('#performance-advanced_options').prop('checked', true).trigger('change');")
        steps.append("$('#performance-y_log_scale').prop('checked', true).trigger('change');")
    return "\n".join(steps)


class Page:
    """One Chromium tab driven over the DevTools protocol."""

    def __init__(self, socket: ClientConnection) -> None:
        self.socket = socket
        self.ids = itertools.count(1)

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        ident = next(self.ids)
        self.socket.send(json.dumps({"id": ident, "method": method, "params": params}))
        while True:
            message = json.loads(self.socket.recv())
            if message.get("id") == ident:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return message.get("result", {})

    def evaluate(self, expression: str) -> Any:
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        return result.get("result", {}).get("value")

    def wait(self, timeout: float, what: str, unless: str = "", settle: float = 2.0) -> str:
        """The plot's image (as :data:`READY` names it) once it differs from ``unless`` and has stayed
        the same, with the app idle, for ``settle`` seconds; polled every 0.25 s."""
        deadline = time.monotonic() + timeout
        last, since = "", 0.0
        while time.monotonic() < deadline:
            value = self.evaluate(READY)
            if value != last:
                last, since = value, time.monotonic()
            elif value and value != unless and time.monotonic() - since >= settle:
                return value
            time.sleep(0.25)
        raise SystemExit(f"error: {what} not within {timeout:g} s (see Planner Arena's server log)")


def page_socket(port: int, timeout: float = 30) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=2) as answer:
                pages = [t for t in json.load(answer) if t.get("type") == "page"]
            if pages:
                return pages[0]["webSocketDebuggerUrl"]
        except OSError:
            pass
        time.sleep(0.25)
    raise SystemExit(f"error: chromium's DevTools port {port} did not answer within {timeout:g} s")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", type=Path, help="the PNG to write")
    parser.add_argument("--url", default="http://127.0.0.1:8888/")
    parser.add_argument("--family", default=None, help="experiment (map set) to show (default: the first)")
    parser.add_argument("--attribute", default="time", help="benchmark attribute to plot (default time)")
    parser.add_argument("--log-y", action="store_true", help="log scale for the Y axis")
    parser.add_argument("--size", default="1400,1000", help="page width,height in pixels (default 1400,1000)")
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds to wait for each plot")
    parser.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    parser.add_argument("--port", type=int, default=9333)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="arena-shot-") as profile:
        browser = subprocess.Popen(
            [
                args.chromium, "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                f"--remote-debugging-port={args.port}", "--remote-allow-origins=*",
                f"--user-data-dir={profile}", f"--window-size={args.size}", "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )  # fmt: skip
        width, height = (int(v) for v in args.size.split(","))
        try:
            with connect(page_socket(args.port), max_size=None, open_timeout=20) as socket:
                shot = _shoot(Page(socket), args, width, height)
        finally:
            browser.terminate()
            browser.wait(timeout=20)
    args.out.write_bytes(base64.b64decode(shot["data"]))
    print(f"wrote {args.out}")
    return 0


def _shoot(page: Page, args: argparse.Namespace, width: int, height: int) -> dict:
    page.call(
        "Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=1, mobile=False
    )
    page.call("Page.enable")
    page.call("Page.navigate", url=args.url)
    first = page.wait(args.timeout, "the first plot")
    page.evaluate(choose(args.family, args.attribute, args.log_y))
    page.wait(args.timeout, "the plot of the chosen inputs", unless=first)
    return page.call("Page.captureScreenshot", format="png")


if __name__ == "__main__":
    sys.exit(main())
