"""Re-run a recorded flight's controllers on its recorded inputs (`gcs replay`)."""
