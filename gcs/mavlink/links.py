"""One door to every kind of vehicle link: the URL's scheme picks it.

- `serial://DEVICE:BAUD`: `gcs.mavlink.serial_link.SerialLink`;
- anything else is a UDP URL (`udpin://`, `udpout://`, `udp://`): `gcs.mavlink.transport.UdpLink`,
  whose parser also words the error for a scheme that is neither.
"""

from __future__ import annotations

from gcs.mavlink.serial_link import SERIAL_SCHEME, SerialLink, SerialUrl
from gcs.mavlink.transport import LinkUrl, UdpLink


def is_serial_url(url: str) -> bool:
    return url.partition("://")[0] == SERIAL_SCHEME


def check_link_url(url: str) -> None:
    """Raises ValueError naming the URL and what is wrong with it; opens nothing."""
    if is_serial_url(url):
        SerialUrl.parse(url)
    else:
        LinkUrl.parse(url)


async def open_link(url: str) -> UdpLink | SerialLink:
    """The link a URL names, open. ValueError for a malformed URL or a missing serial device."""
    if is_serial_url(url):
        return await SerialLink.open(url)
    return await UdpLink.open(url)
