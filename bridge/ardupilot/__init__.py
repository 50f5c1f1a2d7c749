"""ArduPilot SITL through its JSON physics backend (`--model JSON:<ip>`): UDP, servo frames in,
one JSON line of truth out per frame. The wire, codec, link, servo channels, rate following and
the assembly (with `ARDUPILOT`, its Autopilot object) are here; the UDP endpoint is
bridge/transports/udp.py; steppers, scheduler, signal maps and the session are shared."""
