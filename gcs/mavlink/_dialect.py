"""The single pymavlink import; see `gcs.mavlink.ids` for why the `common` dialect.

Importing this module runs `gcs/mavlink/__init__.py` first, which sets MAVLINK20.
"""

from pymavlink.dialects.v20 import common as mav

__all__ = ["mav"]
