"""MAVLink 2 side of a vehicle: codec, telemetry, streams, UDP links, inbound dispatch."""
