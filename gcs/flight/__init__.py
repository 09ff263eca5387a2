"""`gcs fly`: the formation flown over MAVLink, against the mock fleet or real PX4."""
