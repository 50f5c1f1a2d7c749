"""manta's FMU exporter: a compiled tick as a standalone FMI 2.0 (default) or FMI 3.0
(`fmi_version=3`) Co-Simulation FMU (no Python inside). `export(world, path, dt=...)` for a
World, `export_tick(tick, path)` for a Tick."""
from .errors import CompileError, ExportError
from .export import ExportReport, export, export_tick

__all__ = ["export", "export_tick", "ExportReport", "ExportError", "CompileError"]
