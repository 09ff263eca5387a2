"""A flight across network namespaces: impairment relay, namespace topology, the mock fleet's process."""
