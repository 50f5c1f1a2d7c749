"""What the fake autopilots (fake_px4.py, fake_ardupilot.py) do alike once started: fork a helper
(as PX4's shell commands are forked: the launcher must stop the whole group), write fake.json in
the current folder, then hang (MANTA_FAKE_MODE hang, or stubborn: ignoring SIGTERM) or fly."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from typing import Callable


def run(mode: str, record: dict, fly: Callable[[], int]) -> int:
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(3600)"])
    with open("fake.json", "w") as f:
        json.dump({**record, "cwd": os.getcwd(), "pid": os.getpid(), "pgid": os.getpgid(0),
                   "helper": child.pid}, f)
    if mode in ("hang", "stubborn"):
        if mode == "stubborn":
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
        while True:
            time.sleep(1)
    try:
        return fly()
    finally:
        child.kill()
