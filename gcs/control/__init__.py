"""The paper's control laws: pure numpy functions, arrays shaped (n_agents, 3).

No MAVLink, no zenoh, no clocks, no I/O here: everything that flies a formation is tested in
the ideal model first.
"""
