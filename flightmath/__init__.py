"""Pure geometry shared by `gcs` and `firmware_sim`: frames, quaternions, thrust/attitude.

Both sides must agree exactly on these conventions, so they live in one small package
instead of being written twice.
"""
