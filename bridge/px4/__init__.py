"""PX4 SITL over MAVLink: the wire format, the HIL codec and the per-instance link."""
