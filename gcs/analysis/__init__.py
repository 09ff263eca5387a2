"""Flight traces and the figures of merit computed from them, shared by the ideal model and
the full loop so both report exactly the same numbers."""
