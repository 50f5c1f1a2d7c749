"""Rerun's web viewer renders a manta recording: `rerun --web-viewer run.rrd` on 127.0.0.1,
headless Chromium, a screenshot kept as a test artifact (out/test-artifacts/, git-ignored)."""
from __future__ import annotations

import os
import shutil
import socket
import subprocess
import time
import urllib.parse
import urllib.request
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rerun", reason="pip install 'manta-sim[view]' (or pip install rerun-sdk)")

from headless_chromium import screenshot  # noqa: E402
from peers import require  # noqa: E402
from rrd_read import rerun_process  # noqa: E402

from manta.cli import main  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
ARTIFACT = ROOT / "out" / "test-artifacts" / "rerun_web_viewer.png"

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_http(url: str, timeout: float) -> None:
    end = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(url, timeout=2):
                return
        except OSError:
            if time.monotonic() > end:
                raise
            time.sleep(0.3)


def viewer_drew_the_recording(png: Path) -> bool:
    """The loaded viewer: its 3D scene (left) and the position and velocity plots (right)
    hold coloured strokes (the path, part axes, thrust arrows, series lines); the welcome
    screen and a loading page are grey with a few coloured marks only."""
    import matplotlib.image as mpimg
    img = mpimg.imread(str(png))[..., :3]
    coloured = (img.max(axis=-1) - img.min(axis=-1)) > 0.25
    h, w = coloured.shape
    rows = slice(int(0.06 * h), int(0.75 * h))  # below the top bar, above any time panel
    scene = coloured[rows, int(0.17 * w):int(0.58 * w)]  # clear of a sources panel
    plots = coloured[rows, int(0.62 * w):int(0.98 * w)]
    return bool(scene.mean() > 1e-3 and plots.mean() > 1e-3)


def test_view_web_viewer_renders_a_run(tmp_path):
    require("chromium")                 # MANTA_CHROMIUM, then chromium on PATH
    rrd = tmp_path / "run.rrd"
    assert main(["run", str(ROOT / "examples" / "quadrotor.py"), "--duration", "3", "--dt",
                 "0.04", "--no-plot", "--rrd", str(rrd)]) == 0  # small: quick to load
    env = {**os.environ, "BROWSER": "true", "XDG_CONFIG_HOME": str(tmp_path / "config")}
    rerun = [shutil.which("rerun") or str(Path(os.sys.executable).with_name("rerun"))]
    subprocess.run([*rerun, "analytics", "disable"], env=env, capture_output=True, timeout=60)
    web, grpc = _free_port(), _free_port()
    with rerun_process(["--web-viewer", str(rrd), "--bind", "127.0.0.1",
                        "--web-viewer-port", str(web), "--port", str(grpc)],
                       env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL):
        _wait_http(f"http://127.0.0.1:{web}/", timeout=60)
        source = urllib.parse.quote(f"rerun+http://127.0.0.1:{grpc}/proxy", safe="")
        png = tmp_path / "viewer.png"
        drawn = screenshot(f"http://127.0.0.1:{web}/?url={source}", png,
                           profile=tmp_path / "chromium-profile",
                           done=viewer_drew_the_recording)
        ARTIFACT.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(png, ARTIFACT)
        assert drawn, f"the web viewer did not draw the recording; screenshot: {ARTIFACT}"
        img = __import__("matplotlib.image", fromlist=["imread"]).imread(str(png))
        assert img.shape[:2] == (800, 1200) and np.ptp(img[..., :3]) > 0.5
