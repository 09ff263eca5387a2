import sys
from pathlib import Path

# The shared recorded flight lives with the recording tests (tests/gcs/record/recording_kit.py).
sys.path.insert(0, str(Path(__file__).parents[1] / "record"))
