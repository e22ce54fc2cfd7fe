"""The MAVLink mission protocol (upload, download, clear, set current) as PX4 runs it.

A transcription of PX4's MavlinkMissionManager (src/modules/mavlink/mavlink_mission.cpp) as pure
logic: messages come in through `handle`, go out through `send`, and time is simulation time
handed in by the caller. One transfer at a time (IDLE, SENDLIST = download, GETLIST = upload)
with one partner, the system/component that started it. Like PX4 it starts in float mode (first
request MISSION_REQUEST) and follows the partner: MISSION_ITEM_INT or MISSION_REQUEST_INT switch
to the *_INT messages, their legacy forms back, and a MISSION_ACK MAV_MISSION_UNSUPPORTED during an
upload toggles the mode and asks again (which is how MAVSDK, which only speaks *_INT, gets there).

During an upload the item request is sent again every 250 ms without an answer; 5 s without a
message from the partner ends any transfer with the STATUSTEXT "Operation timeout" and no ACK.
An upload only replaces the stored list when its last item arrived and every item was accepted;
a refused item ends the transfer with MISSION_ACK carrying the refusal and the old list stays.
"""

from __future__ import annotations

import math
from enum import Enum
from functools import partial
from typing import Callable

from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_FAILED, MAVLinkMessage, mav
from fsw.cobot.mission import ALL, GLOBAL_FRAMES, MAX_ITEMS, MISSION, MissionItem, MissionStore, validate_item

PROTOCOL_TIMEOUT_US = 5_000_000  # MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT
RETRY_TIMEOUT_US = 250_000  # MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT
NO_MISSION_TOTAL = 0xFFFF  # MISSION_CURRENT.total when there is no mission (PX4, MAVLink spec)

_FLOAT_FRAME = {mav.MAV_FRAME_GLOBAL_INT: mav.MAV_FRAME_GLOBAL,
                mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: mav.MAV_FRAME_GLOBAL_RELATIVE_ALT}
_INT_FRAME = {f: i for i, f in _FLOAT_FRAME.items()}
_CRITICAL = mav.MAV_SEVERITY_CRITICAL


class State(Enum):
    IDLE = 0
    SENDLIST = 1  # download: the partner requests our items
    GETLIST = 2  # upload: we request the partner's items


def item_from_int(msg: MAVLinkMessage) -> MissionItem:
    """A MISSION_ITEM_INT as stored; a global frame is stored as its *_INT form (x, y are 1e7 degrees)."""
    return MissionItem(msg.seq, _INT_FRAME.get(msg.frame, msg.frame), msg.command, msg.current, msg.autocontinue,
                       msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z, msg.mission_type)


def item_from_float(msg: MAVLinkMessage) -> MissionItem | int:
    """A legacy MISSION_ITEM as stored, or the MAV_MISSION_RESULT refusing it."""
    return item_from_degrees(msg.seq, msg.frame, msg.command, msg.current, msg.autocontinue, msg.param1, msg.param2,
                             msg.param3, msg.param4, msg.x, msg.y, msg.z, msg.mission_type)


def item_from_degrees(seq: int, frame: int, command: int, current: int, autocontinue: int, param1: float,
                      param2: float, param3: float, param4: float, x: float, y: float, z: float,
                      mission_type: int) -> MissionItem | int:
    """An item given as MISSION_ITEM gives it (a global position in degrees), as stored, or the
    MAV_MISSION_RESULT refusing it (a QGroundControl plan file's items too).

    PX4 takes the *_INT frames only in MISSION_ITEM_INT; a NaN position cannot be stored as integers.
    """
    if frame in _FLOAT_FRAME:
        return mav.MAV_MISSION_UNSUPPORTED_FRAME
    if frame in GLOBAL_FRAMES:
        if not math.isfinite(x):
            return mav.MAV_MISSION_INVALID_PARAM5_X
        if not math.isfinite(y):
            return mav.MAV_MISSION_INVALID_PARAM6_Y
        x, y = x * 1e7, y * 1e7
    return MissionItem(seq, _INT_FRAME.get(frame, frame), command, current, autocontinue, param1, param2, param3, param4,
                       _whole(x), _whole(y), z, mission_type)


def _whole(value: float) -> int:
    return round(value) if math.isfinite(value) else 0


class MissionProtocol:
    """PX4's mission manager for one link: `m` encodes (a pymavlink MAVLink object), `send` queues."""

    def __init__(self, m, send: Callable[[MAVLinkMessage], None], store: MissionStore, sysid: int, compid: int):
        self._m = m
        self._send = send
        self.store = store
        self.sysid = sysid
        self.compid = compid
        self.state = State.IDLE
        self.int_mode = False  # PX4: _int_mode{false}
        self._partner = (0, 0)
        self._type = MISSION
        self._seq = 0  # next item to send (download) or to receive (upload)
        self._count = 0
        self._received: list[MissionItem] = []
        self._last_recv = 0
        self._last_sent = 0
        self._handlers: dict[int, Callable[[MAVLinkMessage, int], None]] = {
            mav.MAVLINK_MSG_ID_MISSION_ACK: self._on_ack,
            mav.MAVLINK_MSG_ID_MISSION_SET_CURRENT: self._on_set_current,
            mav.MAVLINK_MSG_ID_MISSION_REQUEST_LIST: self._on_request_list,
            mav.MAVLINK_MSG_ID_MISSION_REQUEST: partial(self._on_request, int_mode=False),
            mav.MAVLINK_MSG_ID_MISSION_REQUEST_INT: partial(self._on_request, int_mode=True),
            mav.MAVLINK_MSG_ID_MISSION_COUNT: self._on_count,
            mav.MAVLINK_MSG_ID_MISSION_ITEM: partial(self._on_item, int_mode=False),
            mav.MAVLINK_MSG_ID_MISSION_ITEM_INT: partial(self._on_item, int_mode=True),
            mav.MAVLINK_MSG_ID_MISSION_CLEAR_ALL: self._on_clear_all,
        }

    # --- interface ------------------------------------------------------------------------------
    def handle(self, msg: MAVLinkMessage, now_usec: int) -> bool:
        """Run a mission-protocol message addressed to this autopilot; False for anything else.

        PX4 (CHECK_SYSID_COMPID_MISSION) takes only its own system id, and its component id,
        MAV_COMP_ID_MISSIONPLANNER or MAV_COMP_ID_ALL: a broadcast system id 0 is not for it.
        """
        handler = self._handlers.get(msg.get_msgId())
        if handler is None or msg.target_system != self.sysid or msg.target_component not in (
                self.compid, mav.MAV_COMP_ID_MISSIONPLANNER, mav.MAV_COMP_ID_ALL):
            return False
        handler(msg, now_usec)
        return True

    def tick(self, now_usec: int) -> None:
        """Retransmit the pending item request, or give up a transfer whose partner went silent."""
        if self.state is State.GETLIST and now_usec - self._last_sent > RETRY_TIMEOUT_US:
            self._request(now_usec)
        elif self.state is not State.IDLE and now_usec - self._last_recv > PROTOCOL_TIMEOUT_US:
            self._text("Operation timeout")
            self.state = State.IDLE

    def set_current(self, seq: int) -> int:
        """MAV_CMD_DO_SET_MISSION_CURRENT / MISSION_SET_CURRENT: the MAV_RESULT; MISSION_CURRENT on success."""
        if not self.store.set_current(seq):
            return RESULT_FAILED
        self._send(self.current_message())
        return RESULT_ACCEPTED

    def current_message(self, mission_state: int | None = None, mission_mode: int = 0) -> MAVLinkMessage:
        """MISSION_CURRENT; the state defaults to what the store alone tells (no mission / not started)."""
        count = len(self.store.items(MISSION))
        if mission_state is None:
            mission_state = mav.MISSION_STATE_NOT_STARTED if count else mav.MISSION_STATE_NO_MISSION
        return self._m.mission_current_encode(self.store.current_seq, count or NO_MISSION_TOTAL, mission_state,
                                              mission_mode)

    def reached(self, seq: int) -> MAVLinkMessage:
        return self._m.mission_item_reached_encode(seq)

    # --- handlers (PX4's handle_mission_*) ----------------------------------------------------
    def _on_ack(self, msg: MAVLinkMessage, now: int) -> None:
        if _source(msg) != self._partner:
            self._text("REJ. WP CMD: partner id mismatch")
        elif self.state is State.SENDLIST and msg.mission_type == self._type:
            self.state = State.IDLE  # the download is over, whatever the partner's verdict
        elif self.state is State.GETLIST and msg.type == mav.MAV_MISSION_UNSUPPORTED:
            self.int_mode = not self.int_mode  # the partner does not speak this request's flavour
            self._request(now)
        elif self.state is State.GETLIST and msg.type == mav.MAV_MISSION_OPERATION_CANCELLED:
            self.state = State.IDLE

    def _on_set_current(self, msg: MAVLinkMessage, now: int) -> None:
        if self.state is not State.IDLE:
            self._text("WPM: IGN WP CURR CMD: Busy")
        elif self.set_current(msg.seq) != RESULT_ACCEPTED:
            self._text("WPM: WP CURR CMD: Not in list")

    def _on_request_list(self, msg: MAVLinkMessage, now: int) -> None:
        if self._seq == len(self.store.items(self._type)):
            self.state = State.IDLE  # a finished download whose final ACK got lost
        again = (self.state is State.SENDLIST and msg.mission_type == self._type and _source(msg) == self._partner)
        if self.state is not State.IDLE and not again:
            self._text("Mission download request ignored, already active", mav.MAV_SEVERITY_INFO)
            return
        self.state = State.SENDLIST
        self._begin(msg, now, len(self.store.items(msg.mission_type)))
        self._last_sent = now
        self._send(self._m.mission_count_encode(*self._partner, self._count, self._type))

    def _on_request(self, msg: MAVLinkMessage, now: int, int_mode: bool) -> None:
        self.int_mode = int_mode
        if _source(msg) != self._partner:
            self._text("WPM: REJ. CMD: partner id mismatch")
            return
        if self.state is State.GETLIST:
            self._text("WPM: REJ. CMD: Busy")
        if self.state is not State.SENDLIST or msg.mission_type != self._type:
            return  # PX4 ignores requests without a download silently (buggy OSDs send them)
        self._last_recv = now
        items = self.store.items(self._type)
        if msg.seq == self._seq and self._seq < self._count:
            self._seq += 1
        elif msg.seq != self._seq - 1:  # neither the next item nor the last one again
            self._abort(mav.MAV_MISSION_ERROR, "WPM: REJ. CMD: Req. WP was unexpected")
            return
        if msg.seq >= len(items):  # the list changed under the download
            self._abort(mav.MAV_MISSION_ERROR, "WPM: REJ. CMD: Req. WP was unexpected")
            return
        self._last_sent = now
        self._send(self._encode_item(items[msg.seq]))

    def _on_count(self, msg: MAVLinkMessage, now: int) -> None:
        source = _source(msg)
        if self.state is State.SENDLIST:
            self._text("WPM: IGN MISSION_COUNT: Busy")
            self._ack(source, mav.MAV_MISSION_ERROR)
        elif self.state is State.GETLIST:
            self._last_recv = now
            if source != self._partner:
                self._ack(source, mav.MAV_MISSION_ERROR)
            elif self._seq == 0:
                self._request(now)  # our first request got lost: the partner sent its count again
            else:  # PX4 does not restart an upload under way; it refuses the new count and goes on
                self._text("WPM: REJ. CMD: Busy")
                self._ack(source, mav.MAV_MISSION_ERROR)
        else:
            self._begin(msg, now, msg.count)
            self._start_upload(now)

    def _start_upload(self, now: int) -> None:
        limit = MAX_ITEMS.get(self._type)
        if limit is None:
            self._ack(self._partner, mav.MAV_MISSION_INVALID)
        elif self._count > limit:
            self._ack(self._partner, mav.MAV_MISSION_NO_SPACE)
        elif self._count == 0:
            self.store.clear(self._type)
            self._ack(self._partner, mav.MAV_MISSION_ACCEPTED)
        else:
            self.state = State.GETLIST
            self._received = []
            self._request(now)

    def _on_item(self, msg: MAVLinkMessage, now: int, int_mode: bool) -> None:
        self.int_mode = int_mode
        if _source(msg) != self._partner:
            self._text("REJ. MIS ITEM: partner id mismatch")
        elif msg.mission_type != self._type:
            self._ack(self._partner, mav.MAV_MISSION_ERROR)
        elif self.state is State.IDLE and self._seq == msg.seq + 1:
            self._ack(self._partner, mav.MAV_MISSION_ACCEPTED)  # our final ACK got lost: the last item again
        elif self.state is not State.GETLIST:
            self._text("IGN MISSION_ITEM: No transfer" if self.state is State.IDLE else "IGN MISSION_ITEM: Busy")
            self._ack(self._partner, mav.MAV_MISSION_ERROR)
        else:
            self._last_recv = now
            if msg.seq == self._seq:  # any other item is ignored: the retry asks for the right one
                self._receive(item_from_int(msg) if int_mode else item_from_float(msg), now)

    def _receive(self, item: MissionItem | int, now: int) -> None:
        result = item if isinstance(item, int) else validate_item(item, self._count)
        if result != mav.MAV_MISSION_ACCEPTED:
            self._abort(result, "IGN MISSION_ITEM: Invalid item")
            return
        self._received.append(item)
        self._seq += 1
        if self._seq < self._count:
            self._request(now)
            return
        self.state = State.IDLE
        self.store.replace(self._type, self._received)
        self._ack(self._partner, mav.MAV_MISSION_ACCEPTED)

    def _on_clear_all(self, msg: MAVLinkMessage, now: int) -> None:
        if self.state is not State.IDLE:
            self._text("WPM: IGN CLEAR CMD: Busy")
            return
        self._type = msg.mission_type
        if self._type in MAX_ITEMS or self._type == ALL:
            self.store.clear(self._type)
            self._ack(_source(msg), mav.MAV_MISSION_ACCEPTED)
        else:
            self._ack(_source(msg), mav.MAV_MISSION_INVALID)

    # --- helpers ------------------------------------------------------------------------------
    def _begin(self, msg: MAVLinkMessage, now: int, count: int) -> None:
        """A new transfer with the sender of `msg` as partner."""
        self._partner = _source(msg)
        self._type = msg.mission_type
        self._seq = 0
        self._count = count
        self._last_recv = now

    def _abort(self, result: int, text: str) -> None:
        self.state = State.IDLE
        self._ack(self._partner, result)
        self._text(text)

    def _request(self, now: int) -> None:
        encode = self._m.mission_request_int_encode if self.int_mode else self._m.mission_request_encode
        self._last_sent = now
        self._send(encode(*self._partner, self._seq, self._type))

    def _encode_item(self, item: MissionItem) -> MAVLinkMessage:
        """The item in the partner's flavour; `current` marks the current mission item, as in PX4."""
        current = int(item.mission_type == MISSION and item.seq == self.store.current_seq)
        head = (*self._partner, item.seq)
        tail = (item.command, current, item.autocontinue, item.param1, item.param2, item.param3, item.param4)
        if self.int_mode:
            return self._m.mission_item_int_encode(*head, item.frame, *tail, item.x, item.y, item.z, item.mission_type)
        x, y = (item.x * 1e-7, item.y * 1e-7) if item.frame in GLOBAL_FRAMES else (float(item.x), float(item.y))
        return self._m.mission_item_encode(*head, _FLOAT_FRAME.get(item.frame, item.frame), *tail, x, y, item.z,
                                           item.mission_type)

    def _ack(self, target: tuple[int, int], result: int) -> None:
        self._send(self._m.mission_ack_encode(*target, result, self._type))

    def _text(self, text: str, severity: int = _CRITICAL) -> None:
        self._send(self._m.statustext_encode(severity, text.encode()))


def _source(msg: MAVLinkMessage) -> tuple[int, int]:
    return msg.get_srcSystem(), msg.get_srcComponent()
