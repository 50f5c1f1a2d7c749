"""Moved: PX4's assembly is `bridge.px4.assemble`, a mixed fleet's `bridge.fleet`. This name
stays for code written against it."""
from .px4.assemble import px4_lockstep
from .scheduler import close

__all__ = ["px4_lockstep", "close"]
