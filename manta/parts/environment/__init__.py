"""Environment parts: what a world field mounts on each craft (the wind's live parameters and
its turbulence filters)."""
from .wind import WindState, equip_crafts

__all__ = ["WindState", "equip_crafts"]
