"""MAVLink telemetry logs (.tlog), the format QGroundControl, MAVProxy and pymavlink read.

A record is an 8-byte big-endian timestamp (microseconds since the UNIX epoch) followed by one
raw MAVLink frame. The flight software runs on simulation time, so a record is stamped with the
wall clock at the start of the run plus the simulation time: log tools show plausible dates and
the spacing of simulation time. Logging must never disturb flight, so a write error is logged
once and disables the log instead of raising.
"""

from __future__ import annotations

import logging
import struct
from dataclasses import dataclass
from pathlib import Path

from fsw.core.mavlink import DatagramParser, MAVLinkMessage, mav

log = logging.getLogger("tlog")

STAMP = struct.Struct(">Q")
FLUSH_INTERVAL_USEC = 1_000_000  # of simulation time: a killed run loses at most this much
_CRC_LEN = 2


class TlogWriter:
    """Writes stamped frames to a .tlog (replacing an older one), buffered in memory."""

    def __init__(self, path: Path | str, epoch_usec: int):
        self.path = Path(path)
        self.epoch_usec = epoch_usec
        self._buf = bytearray()
        self._next_flush_usec = FLUSH_INTERVAL_USEC
        self._file = None
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "wb")
        except OSError as exc:
            self._disable(exc)

    @property
    def enabled(self) -> bool:
        return self._file is not None

    def write(self, sim_time_usec: int, frame: bytes | bytearray) -> None:
        """Log one raw MAVLink frame sent or received at simulation time `sim_time_usec`."""
        if self._file is None:
            return
        self._buf += STAMP.pack(self.epoch_usec + sim_time_usec)
        self._buf += frame
        if sim_time_usec >= self._next_flush_usec:
            self._next_flush_usec = sim_time_usec + FLUSH_INTERVAL_USEC
            self.flush()

    @property
    def size(self) -> int:
        """Bytes logged so far, the buffered ones included: where the next record begins."""
        return (self._file.tell() if self._file is not None else 0) + len(self._buf)

    def since(self, offset: int) -> bytes:
        """The records logged from `offset` (a `size` taken earlier) on, flushed and read back."""
        self.flush()
        if self._file is None:
            return b""
        try:
            with open(self.path, "rb") as f:
                f.seek(offset)
                return f.read()
        except OSError as exc:
            log.warning("telemetry log %s cannot be read back: %s", self.path, exc)
            return b""

    def flush(self) -> None:
        if self._file is None or not self._buf:
            return
        try:
            self._file.write(self._buf)
            self._file.flush()  # to the OS now: the buffer above is what bounds the loss
        except OSError as exc:
            self._disable(exc)
        self._buf.clear()

    def close(self) -> None:
        self.flush()
        if self._file is not None:
            self._close_quietly()

    def _disable(self, exc: OSError) -> None:
        log.warning("telemetry log %s disabled: %s", self.path, exc)
        if self._file is not None:
            self._close_quietly()

    def _close_quietly(self) -> None:
        try:
            self._file.close()
        except OSError:
            pass
        self._file = None


class TlogError(Exception):
    """A .tlog that cannot be read, or is not a sequence of stamped MAVLink frames."""


@dataclass(frozen=True)
class Record:
    stamp_usec: int
    msg: MAVLinkMessage


@dataclass(frozen=True)
class Tlog:
    records: list[Record]
    truncated: bool  # the last record was cut short (a killed run) and is ignored
    dropped: int  # frames with a bad checksum or an id outside the dialect


def read_tlog(path: Path | str) -> Tlog:
    """Every record of a .tlog decoded with the Shapeshifter dialect."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise TlogError(f"{path}: {exc.strerror or exc}") from None
    parser = DatagramParser()
    records: list[Record] = []
    offset = 0
    while offset < len(data):
        end = _record_end(data, offset, path)
        if end > len(data):
            return Tlog(records, True, parser.dropped)
        (stamp,) = STAMP.unpack_from(data, offset)
        records.extend(Record(stamp, msg) for msg in parser.parse(data[offset + STAMP.size:end]))
        offset = end
    return Tlog(records, False, parser.dropped)


def _record_end(data: bytes, offset: int, path: Path | str) -> int:
    """Offset just past the record at `offset`; past the end of `data` when it is cut short."""
    start = offset + STAMP.size
    if start + 3 > len(data):
        return start + 3
    magic, length = data[start], data[start + 1]
    if magic == mav.PROTOCOL_MARKER_V2:
        signed = data[start + 2] & mav.MAVLINK_IFLAG_SIGNED
        return start + mav.HEADER_LEN_V2 + length + _CRC_LEN + (mav.MAVLINK_SIGNATURE_BLOCK_LEN if signed else 0)
    if magic == mav.PROTOCOL_MARKER_V1:
        return start + mav.HEADER_LEN_V1 + length + _CRC_LEN
    raise TlogError(f"{path}: not a MAVLink telemetry log (no frame start at byte {start})")
