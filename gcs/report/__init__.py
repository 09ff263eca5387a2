"""The flight report (`gcs report`): figures after the paper's Figures 3–5 and a summary."""
