"""ArduPilot SITL through its JSON physics backend (`--model JSON:<ip>`): UDP, servo frames in,
one JSON line of truth out per frame. Only the codec, the transport and the link are here; the
steppers, scheduler, mapping and conversions are the PX4 bridge's."""
