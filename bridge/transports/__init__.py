"""Byte transports, where frames travel: `TcpServer` (PX4), `UdpEndpoint` (ArduPilot's JSON
backend) and `MemoryTransport` (tests, benchmarks), and what they share (`base`: `Transport`,
`PeerGone`). No parsing, no protocol, no timing policy here."""
