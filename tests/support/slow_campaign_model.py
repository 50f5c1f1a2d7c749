"""A MODEL.py for the campaign's resilience tests: scale_cli_model's quadrotor (hover throttle,
dispersed mass, its climb measured), each chunk held a quarter of a second longer in its metric
(asleep, no CPU taken), so a campaign of 16 chunks lasts seconds on any machine and a process
can be killed halfway through it."""
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from scale_cli_model import build, dispersions, inputs  # noqa: E402,F401

HOLD_S = 0.25


def _climb(traj):
    time.sleep(HOLD_S)
    return traj["quad.position"][:, -1, 2] - traj["quad.position"][:, 0, 2]


metrics = {"climb": _climb}
