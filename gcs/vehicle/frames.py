"""One mission frame from many vehicle frames.

Every PX4 reports LOCAL_POSITION_NED in its own frame around its EKF origin (GPS_GLOBAL_ORIGIN,
set at boot from its own GPS). The mission's common frame is PX4's kind of local frame around
one reference point, the site: the mission's `[site]`, or, without one, the EKF origin of the
fleet's first aircraft. Each vehicle's positions enter the common frame through its own origin
(`flightmath.geodesy`), here, once; nothing above the vehicle layer sees a vehicle's own frame.

GPS_GLOBAL_ORIGIN states the origin in 1e-7 degree and millimetre units: an origin PX4 holds
more finely than that places its vehicle within 5.6 mm (north) and 3.8 mm (east, at 47°) of
where it is.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

from flightmath.geodesy import FrameTransform, GeoPoint, MapProjection

log = logging.getLogger(__name__)


@dataclass
class SiteReference:
    """The common frame's reference point, shared by every vehicle of a flight.

    Given by the mission (`site`), or adopted from the first GPS_GLOBAL_ORIGIN of the vehicle
    named `adopt_from`; once set it never moves, even if that vehicle resets its origin.
    """

    site: GeoPoint | None = None
    adopt_from: str | None = None

    def __post_init__(self) -> None:
        self.source = "mission [site]" if self.site is not None else f"EKF origin of {self.adopt_from}"

    def offer(self, vehicle: str, origin: GeoPoint) -> None:
        if self.site is None and vehicle == self.adopt_from:
            self.site = origin
            log.info(
                "mission frame: the EKF origin of %s (%.7f, %.7f, %.2f m)",
                vehicle, origin.lat_deg, origin.lon_deg, origin.alt_m,
            )  # fmt: skip


class VehicleFrame:
    """One vehicle's frame in the common one: follows its GPS_GLOBAL_ORIGIN, resets included."""

    def __init__(self, vehicle: str, reference: SiteReference) -> None:
        self.vehicle = vehicle
        self.reference = reference
        self.origin: GeoPoint | None = None
        self.to_common: FrameTransform | None = None  # None until origin and site are known
        self.to_local: FrameTransform | None = None

    @property
    def known(self) -> bool:
        return self.to_common is not None

    def on_origin(self, origin: GeoPoint) -> None:
        if origin == self.origin:
            return
        previous, self.origin = self.origin, origin
        self.reference.offer(self.vehicle, origin)
        if previous is not None:
            jump = MapProjection(previous).project(origin)
            log.warning(
                "vehicle %s reset its EKF origin: its local frame moved %.2f m north, %.2f m east,"
                " %.2f m down", self.vehicle, *jump,
            )  # fmt: skip
        self._update()

    def refresh(self) -> bool:
        """Pick up a site adopted after this vehicle's origin arrived; True once known."""
        if self.to_common is None and self.origin is not None:
            self._update()
        return self.to_common is not None

    def _update(self) -> None:
        site = self.reference.site
        if site is None or self.origin is None:
            return
        self.to_common = FrameTransform.between(self.origin, site)
        self.to_local = self.to_common.inverse()
        if math.hypot(self.to_common.b_n, self.to_common.b_e) > 10_000:
            log.warning("vehicle %s: EKF origin %.0f km from the site", self.vehicle,
                        math.hypot(self.to_common.b_n, self.to_common.b_e) / 1000)  # fmt: skip
