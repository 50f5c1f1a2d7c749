"""Observers of a flight (the scheduler calls `on_session_start`, `on_tick`, `on_session_end`):
`log` (the live status line, the CSV flight log and its plot), `rerun` (a Rerun recording)."""
