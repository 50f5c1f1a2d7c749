"""Headless Chromium driven over the DevTools protocol (tornado's websocket client): open a
page, wait until it has drawn, save a screenshot. Used by the marked web-viewer test."""
from __future__ import annotations

import asyncio
import base64
import json
import re
import subprocess
import time
import urllib.request
from pathlib import Path
from typing import Callable

import peers
from peer_process import stop

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run",
         "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
         # everything stays on 127.0.0.1: the viewer's update check and telemetry fail fast
         "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1")


def find_chromium() -> str | None:
    """Chromium from $MANTA_CHROMIUM, then PATH (tests/support/peers.py); None without it."""
    found = peers.find("chromium")
    return None if found is None else str(found)


def _devtools_port(proc: subprocess.Popen, timeout: float) -> int:
    end = time.monotonic() + timeout
    for line in proc.stderr:
        m = re.search(r"DevTools listening on ws://127\.0\.0\.1:(\d+)/", line)
        if m:
            return int(m.group(1))
        if time.monotonic() > end:
            break
    raise RuntimeError("headless Chromium did not open its DevTools port")


class _Page:
    def __init__(self, ws) -> None:
        self.ws, self.next_id = ws, 0

    async def call(self, method: str, **params) -> dict:
        self.next_id += 1
        mine = self.next_id
        await self.ws.write_message(json.dumps({"id": mine, "method": method, "params": params}))
        while True:
            msg = json.loads(await self.ws.read_message())
            if msg.get("id") == mine:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})


async def _shoot(ws_url: str, url: str, png: Path, *, done: Callable[[Path], bool],
                 wait_s: float, every_s: float, size: tuple[int, int]) -> bool:
    from tornado.websocket import websocket_connect
    ws = await websocket_connect(ws_url, max_message_size=64 * 2 ** 20)
    page = _Page(ws)
    await page.call("Emulation.setDeviceMetricsOverride", width=size[0], height=size[1],
                    deviceScaleFactor=1, mobile=False)
    await page.call("Page.navigate", url=url)
    end = time.monotonic() + wait_s
    try:
        while True:
            await asyncio.sleep(every_s)
            shot = await page.call("Page.captureScreenshot", format="png")
            png.write_bytes(base64.b64decode(shot["data"]))
            if done(png):
                return True
            if time.monotonic() > end:
                return False
    finally:
        ws.close()


def screenshot(url: str, png: Path, *, profile: Path, done: Callable[[Path], bool],
               wait_s: float = 150.0, every_s: float = 5.0,
               size: tuple[int, int] = (1200, 800)) -> bool:
    """Open `url` in a fresh headless Chromium (profile folder `profile`) and screenshot it
    into `png` every `every_s` until `done(png)` (True) or `wait_s` have passed (False; the
    last screenshot stays in `png`)."""
    exe = find_chromium()
    if exe is None:
        raise FileNotFoundError(f"no Chromium: {peers.peer('chromium').hint()}")
    proc = subprocess.Popen([exe, *FLAGS, f"--user-data-dir={profile}",
                             "--remote-debugging-address=127.0.0.1",
                             "--remote-debugging-port=0", "about:blank"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        port = _devtools_port(proc, timeout=60.0)
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
            pages = [p for p in json.load(r) if p.get("type") == "page"]
        return asyncio.run(_shoot(pages[0]["webSocketDebuggerUrl"], url, png, done=done,
                                  wait_s=wait_s, every_s=every_s, size=size))
    finally:
        stop(proc, timeout_s=10)
