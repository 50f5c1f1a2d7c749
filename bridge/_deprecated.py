"""bridge's old names, served by manta's one shim mechanism (`manta._deprecated`): registered when
`bridge` is imported, so `from bridge.assemble import px4_lockstep` still works, with a warning."""
from __future__ import annotations

from manta._deprecated import Moved, register

#: (old module, name) -> where it lives now
NAMES = {
    ("bridge.assemble", "px4_lockstep"): Moved("bridge.px4.assemble:px4_lockstep", "0.2.0", "0.4.0"),
    ("bridge.assemble", "close"): Moved("bridge.scheduler:close", "0.2.0", "0.4.0"),
}

register(names=NAMES)
