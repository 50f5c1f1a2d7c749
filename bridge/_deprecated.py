"""bridge's old names, served by manta's one shim mechanism (`manta._deprecated`): registered when
`bridge` is imported, so `from bridge.assemble import px4_lockstep` or `import bridge.scheduler`
still works, with a warning naming the new path."""
from __future__ import annotations

from manta._deprecated import Moved, register

_LAYERS = "0.3.0", "0.4.0"      # bridge/ laid out by its layers (issue 29, item 4)

#: old module -> where it lives now (the same module object)
MODULES = {
    # -- bridge's layers: the lockstep core, signal maps, transports, observers, the CLI --------
    "bridge.scheduler": Moved("bridge.core.scheduler", *_LAYERS),
    "bridge.pacing": Moved("bridge.core.pacing", *_LAYERS),
    "bridge.watchdog": Moved("bridge.core.watchdog", *_LAYERS),
    "bridge.link_base": Moved("bridge.core.link_base", *_LAYERS),
    "bridge.report": Moved("bridge.core.report", *_LAYERS),
    "bridge.signals": Moved("bridge.maps.signals", *_LAYERS),
    "bridge.mapping": Moved("bridge.maps.mapping", *_LAYERS),
    "bridge.convert": Moved("bridge.maps.convert", *_LAYERS),
    "bridge.guess": Moved("bridge.maps.guess", *_LAYERS),
    "bridge.synth": Moved("bridge.px4.synth", *_LAYERS),
    "bridge.ardupilot.transport": Moved("bridge.transports.udp", *_LAYERS),
    "bridge.observe": Moved("bridge.observers.log", *_LAYERS),
    "bridge.session": Moved("bridge.cli.session", *_LAYERS),
    "bridge.models": Moved("bridge.cli.models", *_LAYERS),
    "bridge.map_cli": Moved("bridge.cli.maps", *_LAYERS),
}

#: (old module, name) -> where it lives now
NAMES = {
    ("bridge.assemble", "px4_lockstep"): Moved("bridge.px4.assemble:px4_lockstep", "0.2.0", "0.4.0"),
    ("bridge.assemble", "close"): Moved("bridge.core.scheduler:close", "0.2.0", "0.4.0"),
    # -- bridge's layers (issue 29, item 4): modules whose names now live in several places ----
    ("bridge.transport", "PeerGone"): Moved("bridge.transports.base:PeerGone", *_LAYERS),
    ("bridge.transport", "Transport"): Moved("bridge.transports.base:Transport", *_LAYERS),
    ("bridge.transport", "TcpServer"): Moved("bridge.transports.tcp:TcpServer", *_LAYERS),
    ("bridge.transport", "MemoryTransport"): Moved("bridge.transports.memory:MemoryTransport",
                                                   *_LAYERS),
    ("bridge.observe_rerun", "RerunFlight"): Moved("bridge.observers.rerun:RerunFlight", *_LAYERS),
    ("bridge.observe_rerun", "PATH_EVERY_S"): Moved("bridge.observers.rerun:PATH_EVERY_S",
                                                    *_LAYERS),
    ("bridge.observe_rerun", "add_rerun_arguments"): Moved(
        "bridge.cli.observers:add_rerun_arguments", *_LAYERS),
    ("bridge.observe_rerun", "rerun_observers"): Moved("bridge.cli.observers:rerun_observers",
                                                       *_LAYERS),
    ("bridge.ardupilot.assemble", "Substeps"): Moved("bridge.steppers.substeps:Substeps",
                                                     *_LAYERS),
    ("bridge.fleet", "AUTOPILOTS"): Moved("bridge.autopilots:AUTOPILOTS", *_LAYERS),
}

register(modules=MODULES, names=NAMES)
