"""Ideal-model simulation of the whole hierarchy (no MAVLink): models (3.2) and (4.1), RK4."""
