"""Views of a run for people: a 3D recording with Rerun (`pip install 'manta-sim[view]'`).

    traj.to_rerun("run.rrd", world=world)     # then: rerun run.rrd
"""
from .recording import RERUN_MISSING, open_stream, to_rerun

__all__ = ["RERUN_MISSING", "open_stream", "to_rerun"]
