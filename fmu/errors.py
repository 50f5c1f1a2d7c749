"""Errors of the FMU exporter (builtin subclasses: catch what you understand)."""
from __future__ import annotations


class ExportError(ValueError):
    """The tick or an export option cannot become an FMU; the message says what to change."""


class CompileError(RuntimeError):
    """The C compiler failed or is missing; the message carries the command and its output."""


class MissingCompilerError(CompileError):
    """The C compiler for a target is not installed; `package` is the Debian package with it."""

    def __init__(self, message: str, *, target: str, package: str) -> None:
        super().__init__(message)
        self.target = target
        self.package = package
