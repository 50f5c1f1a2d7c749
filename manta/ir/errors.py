"""The IR's error types: builtin subclasses, so callers catch what they understand."""
from __future__ import annotations

import contextvars

#: The qualified name of the part whose update() is being traced (for error messages).
tracing_part: contextvars.ContextVar[str | None] = contextvars.ContextVar("tracing_part",
                                                                           default=None)


class FrameError(TypeError):
    """Two values in different frames were combined without a rotation between them."""


class ManifoldError(ValueError):
    """A value does not live on the manifold it was declared on."""


def where() -> str:
    part = tracing_part.get()
    return f"part {part!r}" if part else "manta.ir"
