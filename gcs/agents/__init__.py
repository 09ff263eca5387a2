"""One controller per aircraft, using only its own telemetry and its graph neighbours' states.

An agent is exactly what would run on that aircraft's companion computer: it never reads
another vehicle's telemetry, only what its neighbours publish on the bus.
"""
