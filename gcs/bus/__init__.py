"""The inter-agent bus: agents publish their state and read only their graph neighbours'.

The zenoh implementation (`gcs.bus.zenoh_bus`) is the only module in gcs that imports zenoh;
`gcs.bus.memory` serves unit tests. Wire format and key expressions: docs/bus.md.
"""
