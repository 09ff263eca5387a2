"""Flight recording to MCAP: raw MAVLink both ways plus decoded JSON channels."""
