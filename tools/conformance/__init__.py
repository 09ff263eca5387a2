"""The mock measured against real PX4: one scripted client, both autopilots, a table.

    .venv/bin/python -m tools.conformance [--quick] [--markdown docs/px4-conformance.md] [--json F]

`run(kind)` flies the script once against the mock (in-process, real time) or against one PX4
SIH instance, both with the triangle mission's airframe, and returns its figures.
"""
