"""MAVLink 2 for the ground station: the only package in gcs that imports pymavlink.

MAVLINK20 is set before pymavlink is imported anywhere below, so any mavutil use that
creeps in later also speaks MAVLink 2.
"""

import os

os.environ.setdefault("MAVLINK20", "1")
