"""PX4 SITL over MAVLink: the wire format, the HIL codec, the sensors the bridge synthesises for
it, the per-instance link and the assembly (with `PX4`, its Autopilot object)."""
