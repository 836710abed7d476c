"""A small client of the Chrome DevTools protocol, for tests that look at a page as a person does:
headless Chromium (Debian's ``chromium``) with a fresh profile, one page, its console messages,
its network requests and screenshots. Chromium listens on 127.0.0.1 only, on a port it picks.
"""

from __future__ import annotations

import base64
import json
import subprocess
import time
from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")
#: headless, and no connection of Chromium's own (this machine's network is closed to them)
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--hide-scrollbars", "--remote-debugging-address=127.0.0.1", "--remote-debugging-port=0")


class Browser:
    """Chromium started with a profile in ``profile`` (a fresh folder) and one page attached.

    ``events`` keeps every event of the page (method, params) in order.
    """

    def __init__(self, profile: Path, width: int = 1280, height: int = 900, timeout: float = 30.0):
        import websocket

        self.timeout = timeout
        self.log = open(profile / "chromium.log", "w")
        self.proc = subprocess.Popen([str(CHROMIUM), *FLAGS, f"--user-data-dir={profile}",
                                      f"--window-size={width},{height}", "about:blank"],
                                     stdout=self.log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        self.ws, self._id, self.events, self.session = None, 0, [], None
        try:
            port, path = self._endpoint(profile / "DevToolsActivePort")
            self.ws = websocket.create_connection(f"ws://127.0.0.1:{port}{path}", timeout=timeout)
            target = self.send("Target.createTarget", url="about:blank")["targetId"]
            self.session = self.send("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        except BaseException:
            self.close()  # never leave the browser running
            raise

    def _endpoint(self, active: Path) -> tuple[str, str]:
        """Chromium writes its port and browser path into the profile once it listens."""
        end = time.monotonic() + self.timeout
        while time.monotonic() < end:
            lines = active.read_text().split() if active.exists() else []
            if len(lines) == 2:
                return lines[0], lines[1]
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        raise RuntimeError(f"chromium did not start (exit {self.proc.poll()}); see {self.log.name}")

    def send(self, method: str, **params) -> dict:
        """Call a method (on the page once attached) and return its result; events met on the
        way are kept."""
        self._id += 1
        message = {"id": self._id, "method": method, "params": params}
        if self.session:
            message["sessionId"] = self.session
        self.ws.send(json.dumps(message))
        while True:
            reply = json.loads(self.ws.recv())
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            if "method" in reply:
                self.events.append((reply["method"], reply.get("params", {})))

    def wait_for(self, method: str) -> dict:
        """The first event ``method`` (kept or still to come)."""
        end = time.monotonic() + self.timeout
        while time.monotonic() < end:
            for name, params in self.events:
                if name == method:
                    return params
            reply = json.loads(self.ws.recv())
            if "method" in reply:
                self.events.append((reply["method"], reply.get("params", {})))
        raise TimeoutError(method)

    def open(self, url: str) -> None:
        """Load url with the console, the log and the network watched; return after its load
        event (which waits for every image)."""
        for domain in ("Runtime", "Log", "Network", "Page"):
            self.send(f"{domain}.enable")
        self.send("Page.navigate", url=url)
        self.wait_for("Page.loadEventFired")

    def evaluate(self, expression: str):
        result = self.send("Runtime.evaluate", expression=expression, returnByValue=True)
        return result["result"].get("value")

    def screenshot(self, clip: dict | None = None) -> bytes:
        """A PNG of the whole page (or of clip: x, y, width, height in CSS pixels of the page)."""
        if clip is None:
            size = self.send("Page.getLayoutMetrics")["cssContentSize"]
            clip = {"x": 0, "y": 0, "width": size["width"], "height": size["height"]}
        shot = self.send("Page.captureScreenshot", format="png", captureBeyondViewport=True,
                         clip={**clip, "scale": 1})
        return base64.b64decode(shot["data"])

    def close(self) -> None:
        try:
            if self.ws is not None:
                self.ws.close()
        finally:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            self.log.close()
