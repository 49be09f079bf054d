"""A page opened in a real headless Chromium (Debian's ``chromium``), driven over the Chrome
DevTools Protocol with the ``websockets`` client: what it loaded, what failed, what the console
said, and a screenshot. Every wait is bounded."""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
import tempfile
import threading
import time
from pathlib import Path

BROKEN_IMAGES = ("[...document.images].filter(i => !i.complete || i.naturalWidth === 0)"
                 ".map(i => i.getAttribute('src'))")


def chromium() -> str | None:
    """The browser's path; installs Debian's package when running as root and it is absent."""
    for name in ("chromium", "chromium-browser"):
        if shutil.which(name):
            return shutil.which(name)
    import os

    if os.geteuid() == 0 and shutil.which("apt-get"):
        subprocess.run(["apt-get", "install", "-y", "-q", "chromium"], capture_output=True,
                       timeout=600, check=False)
    return shutil.which("chromium")


def inspect_page(url: str, screenshot: Path, *, timeout: float = 60.0) -> dict:
    """Open ``url``; returns {"broken_images", "console_errors", "failed_requests",
    "images", "tables"} and writes a full-page PNG to ``screenshot``."""
    from websockets.sync.client import connect

    exe = chromium()
    if exe is None:
        raise FileNotFoundError("chromium")
    profile = tempfile.mkdtemp(prefix="chromium-")
    proc = subprocess.Popen([exe, "--headless=new", "--no-sandbox", "--disable-gpu",
                             "--remote-debugging-port=0", "--remote-debugging-address=127.0.0.1",
                             f"--user-data-dir={profile}", "--allow-file-access-from-files",
                             "about:blank"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + timeout
    timer = threading.Timer(timeout, proc.kill)  # bounded: a hung browser is killed
    timer.start()
    try:
        port = None
        for line in proc.stderr:  # "DevTools listening on ws://127.0.0.1:PORT/..."
            m = re.search(r"DevTools listening on ws://127\.0\.0\.1:(\d+)/", line)
            if m:
                port = m.group(1)
                break
        # what it writes later is read and dropped: a full pipe would stall the browser
        threading.Thread(target=proc.stderr.read, daemon=True).start()
        if port is None:
            raise TimeoutError("chromium did not open its DevTools port")
        import urllib.request

        targets = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/json",
                                                    timeout=10).read())
        page = next(t for t in targets if t["type"] == "page")
        with connect(page["webSocketDebuggerUrl"], max_size=None, open_timeout=10) as ws:
            return _drive(ws, url, screenshot, deadline)
    finally:
        timer.cancel()
        proc.kill()
        proc.wait(10)
        shutil.rmtree(profile, ignore_errors=True)


def _drive(ws, url, screenshot, deadline) -> dict:
    ids = iter(range(1, 10_000))
    events: list[dict] = []

    def call(method, **params):
        i = next(ids)
        ws.send(json.dumps({"id": i, "method": method, "params": params}))
        while True:
            msg = json.loads(ws.recv(timeout=max(0.1, deadline - time.monotonic())))
            if msg.get("id") == i:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            events.append(msg)

    for domain in ("Page", "Runtime", "Log", "Network"):
        call(f"{domain}.enable")
    call("Page.navigate", url=url)
    while not any(e.get("method") == "Page.loadEventFired" for e in events):
        events.append(json.loads(ws.recv(timeout=max(0.1, deadline - time.monotonic()))))
    broken = call("Runtime.evaluate", expression=BROKEN_IMAGES, returnByValue=True)
    counts = call("Runtime.evaluate", expression="[document.images.length, "
                  "document.querySelectorAll('table').length]", returnByValue=True)
    shot = call("Page.captureScreenshot", format="png", captureBeyondViewport=True)
    screenshot.write_bytes(base64.b64decode(shot["data"]))
    console = [e["params"] for e in events if e.get("method") in (
        "Runtime.exceptionThrown",) or (e.get("method") == "Runtime.consoleAPICalled" and
                                        e["params"].get("type") == "error") or (
        e.get("method") == "Log.entryAdded" and e["params"]["entry"]["level"] == "error")]
    failed = [e["params"] for e in events if e.get("method") == "Network.loadingFailed"]
    n_img, n_tab = counts["result"]["value"]
    return {"broken_images": broken["result"]["value"], "console_errors": console,
            "failed_requests": failed, "images": n_img, "tables": n_tab}
