"""The lockstep core: one world, one sim clock, one session per autopilot (`scheduler`), wall-clock
pacing (`pacing`), the watchdog (`watchdog`), what every link shares (`link_base`), how the bridge
speaks to a person (`report`) and what an autopilot supplies (`autopilot.Autopilot`). It knows
links, steppers and transports by protocol only: no sockets, no MAVLink, no JSON."""
