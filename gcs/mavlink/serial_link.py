"""A MAVLink link over a serial port: a companion computer wired to its autopilot.

URL `serial://DEVICE:BAUD`, e.g. `serial:///dev/ttyACM0:921600` (the device is everything up to
the last colon, so /dev/serial/by-path/... names with colons work). The baud rate is required:
a wrong default would not fail, it would only deliver noise.

pyserial opens the port and sets the line up (raw 8N1 at the baud rate, no flow control, an
exclusive lock so that a second reader cannot steal half the bytes); the link then reads and
writes the port's file descriptor itself, non-blocking, from the event loop (`add_reader` and
`add_writer`). A reader thread handing chunks over with `call_soon_threadsafe` would do too,
but it would add a loop wake-up per chunk and a blocked read() to interrupt at close; on the
loop, bytes reach the channel in the same order and on the same thread as UDP datagrams do,
and closing is immediate. This needs an event loop with `add_reader` (any loop on Linux and
macOS, uvloop included; not Windows' proactor loop).

The stream is cut into whole frames (`gcs.mavlink.stream_framing`), handed on one per
receiver call as a UDP datagram from PX4 would be.
"""

from __future__ import annotations

import asyncio
import errno
import logging
import os
from dataclasses import dataclass

import serial

from gcs.mavlink.stream_framing import MavlinkFrameSplitter
from gcs.mavlink.transport import Receiver

log = logging.getLogger(__name__)

SERIAL_SCHEME = "serial"
_URL_FORM = "serial://DEVICE:BAUD, e.g. serial:///dev/ttyACM0:921600"
_READ_SIZE = 4096
_BITS_PER_BYTE = 10  # 8N1: a start bit, eight data bits, a stop bit


@dataclass(frozen=True)
class SerialUrl:
    device: str
    baud: int

    @classmethod
    def parse(cls, url: str) -> SerialUrl:
        """Raises ValueError naming the URL and what is wrong with it."""
        prefix = f"{SERIAL_SCHEME}://"
        if not url.startswith(prefix):
            raise ValueError(f"bad serial link URL {url!r}: expected {_URL_FORM}")
        device, colon, baud_text = url[len(prefix) :].rpartition(":")
        if not colon or not baud_text:
            raise ValueError(f"bad serial link URL {url!r}: no baud rate; expected {_URL_FORM}")
        if not device:
            raise ValueError(f"bad serial link URL {url!r}: no device; expected {_URL_FORM}")
        if not (baud_text.isascii() and baud_text.isdigit()) or int(baud_text) == 0:
            raise ValueError(f"bad serial link URL {url!r}: baud rate {baud_text!r} is not a positive number")
        return cls(device, int(baud_text))


class SerialLink:
    """One serial port for one vehicle. Open with `await SerialLink.open(url)`; close when done.

    Sends never block the loop: what the port cannot take at once waits in a backlog of at most
    a tenth of a second of line time; a frame that would overflow it is dropped whole (counted
    in `frames_dropped`), as a full UDP socket buffer drops a datagram, because a setpoint that
    old is worse than none, and dropping whole frames keeps the stream frame-aligned. A read
    error (the device unplugged) stops reading and is logged once; the vehicle layer then sees
    the vehicle go quiet, as it would on a dead UDP link.
    """

    def __init__(
        self, url: str, target: SerialUrl, port: serial.Serial, loop: asyncio.AbstractEventLoop
    ) -> None:
        """Use `open`, which opens the port first."""
        self.url = url
        self._target = target
        self._port: serial.Serial | None = port  # None once closed
        self._fd = port.fileno()
        self._loop = loop
        self._receiver: Receiver | None = None
        self._splitter = MavlinkFrameSplitter()
        self._backlog = bytearray()
        self._backlog_limit = max(1024, target.baud // _BITS_PER_BYTE // 10)
        self.frames_dropped = 0
        self.bytes_received = 0
        self.read_error: OSError | None = None

    @property
    def device(self) -> str:
        return self._target.device

    @property
    def baud(self) -> int:
        return self._target.baud

    @property
    def bytes_skipped(self) -> int:
        """Bytes of the incoming stream that were no frame (line noise, a console's text)."""
        return self._splitter.skipped_bytes

    @classmethod
    async def open(cls, url: str) -> SerialLink:
        """Raises ValueError for a malformed URL or a device that does not exist, OSError for a
        device that cannot be opened (permissions, another process holding it), each naming it."""
        target = SerialUrl.parse(url)
        link = cls(url, target, _open_port(url, target), asyncio.get_running_loop())
        os.set_blocking(link._fd, False)  # pyserial opens it so; the loop relies on it
        try:
            link._loop.add_reader(link._fd, link._on_readable)
        except NotImplementedError:
            link.close()
            raise RuntimeError(
                f"serial link {url!r}: this event loop cannot watch a file descriptor"
            ) from None
        log.debug("link %s open on %s at %d baud", url, link.device, link.baud)
        return link

    def set_receiver(self, receiver: Receiver | None) -> None:
        self._receiver = receiver

    def send(self, data: bytes) -> None:
        if self._port is None:
            return
        if self._backlog:
            self._queue(data)
            return
        try:
            written = os.write(self._fd, data)
        except BlockingIOError:
            written = 0
        except OSError as exc:
            self.frames_dropped += 1
            log.debug("serial link %s: write failed: %s", self.url, exc)
            return
        if written < len(data):
            self._backlog += data[written:]  # the rest of a frame begun: never dropped
            self._loop.add_writer(self._fd, self._on_writable)

    def close(self) -> None:
        if self._port is None:
            return
        if not self._loop.is_closed():
            self._loop.remove_reader(self._fd)
            self._loop.remove_writer(self._fd)
        self._port.close()
        self._port = None
        self._backlog.clear()

    def _queue(self, data: bytes) -> None:
        if len(self._backlog) + len(data) > self._backlog_limit:
            self.frames_dropped += 1
            return
        self._backlog += data

    def _on_writable(self) -> None:
        try:
            written = os.write(self._fd, self._backlog)
        except BlockingIOError:
            return
        except OSError as exc:
            log.debug("serial link %s: write failed, %d bytes dropped: %s", self.url, len(self._backlog), exc)
            written = len(self._backlog)
        del self._backlog[:written]
        if not self._backlog:
            self._loop.remove_writer(self._fd)

    def _on_readable(self) -> None:
        try:
            chunk = os.read(self._fd, _READ_SIZE)
        except BlockingIOError:
            return
        except OSError as exc:
            self._stop_reading(exc)
            return
        if not chunk:  # end of file: the device is gone
            self._stop_reading(OSError(errno.EIO, "end of file"))
            return
        self.bytes_received += len(chunk)
        for frame in self._splitter.feed(chunk):
            if self._receiver is not None:
                self._receiver(frame)

    def _stop_reading(self, exc: OSError) -> None:
        # A vanished device stays readable (EIO at once, every time): watching it would spin.
        self.read_error = exc
        self._loop.remove_reader(self._fd)
        log.warning(
            "serial link %s: cannot read %s any more (%s); is it still plugged in?",
            self.url,
            self.device,
            exc,
        )


def _open_port(url: str, target: SerialUrl) -> serial.Serial:
    try:
        return serial.Serial(
            port=target.device, baudrate=target.baud, timeout=0, write_timeout=0, exclusive=True
        )
    except serial.SerialException as exc:
        if exc.errno == errno.ENOENT:
            raise ValueError(f"serial link {url!r}: no device {target.device}") from exc
        raise OSError(f"serial link {url!r}: cannot open {target.device}: {_why(exc)}") from exc
    except ValueError as exc:  # pyserial's own check of the settings, e.g. a baud rate it refuses
        raise ValueError(f"serial link {url!r}: {exc}") from exc


def _why(exc: serial.SerialException) -> str:
    if exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK):  # the exclusive lock is taken
        return "in use (another link or program holds its lock)"
    if exc.errno is not None:
        return os.strerror(exc.errno)
    return str(exc)
