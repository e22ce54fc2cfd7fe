"""SS_NODE_STATUS: the one-line summary every node publishes for supervisors."""

from __future__ import annotations

from fsw.core.mavlink import Codec, mav


def encode_status(codec: Codec, time_usec: int, kind: int, *, armed: bool = False, custom_mode: int = 0,
                  altitude: float = float("nan"), battery: int = -1, members: int = 0, dropped: int = 0) -> bytes:
    msg = codec.mav.ss_node_status_encode(time_usec, kind, codec.sysid if kind != mav.SS_NODE_KIND_SIM else 0,
                                          int(armed), custom_mode, altitude, battery, members, dropped)
    return codec.encode(msg)
