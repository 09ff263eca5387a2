"""PX4-like autopilot: commander state machine, navigator, controllers, parameters."""
