"""ArduPilot SITL through its JSON physics backend (`--model JSON:<ip>`): UDP, servo frames in,
one JSON line of truth out per frame. The wire, codec, transport, link, servo channels and the
assembly are here; steppers, scheduler, mapping, conversions and the session are shared."""
