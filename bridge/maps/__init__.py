"""Signal maps: which of a model's signals feed which autopilot field, and in which conventions.

`signals` (a model's own frames, units and forms -> manta's: `SignalMap`, `SignalView`),
`mapping` (the per-craft inference, map files, `resolve_model`), `guess` (fields guessed from
common spellings, the map template), `convert` (manta <-> autopilot frames, units, geodesy, ISA).
"""
