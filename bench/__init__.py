"""Benchmarks of the whole loop and its parts (not tests: nothing here asserts a time).

Run them all with `.venv/bin/python -m bench.run_all`; see docs/benchmarks.md.
"""
