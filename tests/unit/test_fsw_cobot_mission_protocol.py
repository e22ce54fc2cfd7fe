"""The mission protocol through real bytes: a ground station (255/190) talks to the vehicle (1/1)."""

import math

import pytest

from fsw.core.mavlink import RESULT_ACCEPTED, RESULT_FAILED, Codec, DatagramParser, mav
from fsw.cobot.mission import FENCE, MISSION, RALLY, MissionStore
from fsw.cobot.mission_protocol import MissionProtocol, State

NAN = math.nan
LAT, LON = 473977420, 85455940
GCS = (255, 190)
REQUEST, REQUEST_INT, ITEM, ITEM_INT, ACK, COUNT, CURRENT = (
    getattr(mav, f"MAVLINK_MSG_ID_MISSION_{name}")
    for name in ("REQUEST", "REQUEST_INT", "ITEM", "ITEM_INT", "ACK", "COUNT", "CURRENT"))
TEXT = mav.MAVLINK_MSG_ID_STATUSTEXT


class Link:
    """A ground station and the vehicle's mission protocol, every message encoded and parsed."""

    def __init__(self, store=None, source=GCS):
        self.vehicle = Codec(1, 1)
        self.gcs = Codec(*source)
        self.store = store or MissionStore()
        self.outbox = []
        self.proto = MissionProtocol(self.vehicle.mav, self.outbox.append, self.store, 1, 1)
        self.to_vehicle = DatagramParser()
        self.to_gcs = DatagramParser()

    def send(self, msg, now=0, gcs=None):
        (parsed,) = self.to_vehicle.parse((gcs or self.gcs).encode(msg))
        return self.proto.handle(parsed, now)

    def received(self):
        msgs = self.to_gcs.parse(self.vehicle.encode_all(self.outbox))
        self.outbox.clear()
        return msgs


@pytest.fixture
def link():
    return Link()


def ids(msgs):
    return [m.get_msgId() for m in msgs]


def texts(msgs):
    return [m.text for m in msgs if m.get_msgId() == TEXT]


def plan(m, mission_type=MISSION):
    """What MAVSDK's mission plugin uploads for two waypoints with speed, gimbal, photo, delay and RTL."""
    r, g = mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_FRAME_MISSION
    rows = [
        (r, mav.MAV_CMD_NAV_WAYPOINT, 1, 0.5, 1.0, 0.0, NAN, LAT, LON, 10.0),
        (g, mav.MAV_CMD_DO_CHANGE_SPEED, 0, 1.0, 5.0, -1.0, 0.0, 0, 0, NAN),
        (g, mav.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, 0, -45.0, 0.0, NAN, NAN, 12, 0, 0.0),
        (g, mav.MAV_CMD_IMAGE_START_CAPTURE, 0, 0.0, 0.0, 1.0, NAN, 0, 0, NAN),
        (g, mav.MAV_CMD_NAV_DELAY, 0, 2.0, -1.0, -1.0, -1.0, 0, 0, 0.0),
        (r, mav.MAV_CMD_NAV_WAYPOINT, 0, 0.0, 3.0, 0.0, 90.0, LAT + 2000, LON - 1500, 12.5),
        (g, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, NAN, NAN, NAN, NAN, 0, 0, 0.0),
    ]
    return [m.mission_item_int_encode(1, 1, seq, frame, cmd, cur, 1, p1, p2, p3, p4, x, y, z, mission_type)
            for seq, (frame, cmd, cur, p1, p2, p3, p4, x, y, z) in enumerate(rows)]


def fence_items(m):
    f = mav.MAV_FRAME_GLOBAL_INT
    vertex = mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
    return [m.mission_item_int_encode(1, 1, i, f, vertex, 0, 1, 3.0, 0, 0, 0, LAT + dx, LON + dy, 0.0, FENCE)
            for i, (dx, dy) in enumerate([(0, 0), (1000, 0), (0, 1000)])]


def upload(link, items, mission_type=MISSION, now=0):
    """MAVSDK's upload: *_INT only, a legacy request is refused with UNSUPPORTED. All the vehicle sent."""
    link.send(link.gcs.mav.mission_count_encode(1, 1, len(items), mission_type), now)
    seen, pending = [], link.received()
    while pending:
        msg = pending.pop(0)
        seen.append(msg)
        if msg.get_msgId() == REQUEST:
            link.send(link.gcs.mav.mission_ack_encode(1, 1, mav.MAV_MISSION_UNSUPPORTED, mission_type), now)
        elif msg.get_msgId() == REQUEST_INT:
            link.send(items[msg.seq], now)
        pending += link.received()
    return seen


def download(link, mission_type=MISSION, legacy=False):
    m = link.gcs.mav
    link.send(m.mission_request_list_encode(1, 1, mission_type))
    (count,) = link.received()
    assert count.get_msgId() == COUNT and (count.target_system, count.target_component) == GCS
    request = m.mission_request_encode if legacy else m.mission_request_int_encode
    items = []
    for seq in range(count.count):
        link.send(request(1, 1, seq, mission_type))
        items += link.received()
    link.send(m.mission_ack_encode(1, 1, mav.MAV_MISSION_ACCEPTED, mission_type))
    assert link.proto.state is State.IDLE
    return items


def body(msg):
    """The wire bytes of an item without its addressing."""
    values = [0 if f in ("target_system", "target_component") else getattr(msg, f) for f in msg.ordered_fieldnames]
    return msg.unpacker.pack(*values)


def final_ack(msgs):
    acks = [m for m in msgs if m.get_msgId() == ACK]
    assert len(acks) == 1 and (acks[0].target_system, acks[0].target_component) == GCS
    return acks[0].type


# --- upload and download -----------------------------------------------------------------------

def test_round_trip_is_byte_identical(link):
    items = plan(link.gcs.mav)
    seen = upload(link, items)
    assert ids(seen)[:2] == [REQUEST, REQUEST_INT]  # PX4 starts in float mode; MAVSDK refuses it
    assert final_ack(seen) == mav.MAV_MISSION_ACCEPTED
    assert all((m.target_system, m.target_component) == GCS for m in seen)
    assert link.proto.state is State.IDLE and link.store.current_seq == 0
    back = download(link)
    assert ids(back) == [ITEM_INT] * len(items)
    assert [body(m) for m in back] == [body(m) for m in items]


def test_upload_announces_once_and_int_mode_sticks(link):
    changes = []
    link.store.on_change(lambda t, items_changed: changes.append((t, items_changed)))
    upload(link, plan(link.gcs.mav))
    assert changes == [(MISSION, True)]
    seen = upload(link, plan(link.gcs.mav)[:3])
    assert ids(seen)[0] == REQUEST_INT  # the partner spoke *_INT last time
    assert final_ack(seen) == mav.MAV_MISSION_ACCEPTED and len(link.store.items(MISSION)) == 3


def test_legacy_float_items(link):
    m = link.gcs.mav
    link.send(m.mission_count_encode(1, 1, 1, MISSION))
    assert ids(link.received()) == [REQUEST]
    link.send(m.mission_item_encode(1, 1, 0, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_CMD_NAV_WAYPOINT, 1, 1,
                                    0.0, 1.0, 0.0, NAN, 47.397742, 8.545594, 10.0, MISSION))
    assert final_ack(link.received()) == mav.MAV_MISSION_ACCEPTED
    (item,) = link.store.items(MISSION)
    assert item.frame == mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert abs(item.x - LAT) < 40 and abs(item.y - LON) < 40  # a float32 step at 47 deg is 38e-7 deg
    (back,) = download(link, legacy=True)
    assert back.get_msgId() == ITEM and back.frame == mav.MAV_FRAME_GLOBAL_RELATIVE_ALT
    assert back.x == pytest.approx(47.397742, abs=1e-5)
    (back,) = download(link)
    assert back.get_msgId() == ITEM_INT and back.x == item.x


@pytest.mark.parametrize("frame, x, y, result", [
    (mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 47.4, 8.5, mav.MAV_MISSION_UNSUPPORTED_FRAME),  # *_INT needs ITEM_INT
    (mav.MAV_FRAME_GLOBAL, NAN, 8.5, mav.MAV_MISSION_INVALID_PARAM5_X),
    (mav.MAV_FRAME_GLOBAL, 47.4, NAN, mav.MAV_MISSION_INVALID_PARAM6_Y),
])
def test_legacy_item_refusals(link, frame, x, y, result):
    m = link.gcs.mav
    link.send(m.mission_count_encode(1, 1, 1, MISSION))
    link.received()
    link.send(m.mission_item_encode(1, 1, 0, frame, mav.MAV_CMD_NAV_WAYPOINT, 1, 1, 0, 0, 0, NAN, x, y, 10.0, 0))
    assert final_ack(link.received()) == result
    assert link.store.items(MISSION) == ()


def test_refused_item_keeps_the_old_mission(link):
    upload(link, plan(link.gcs.mav))
    old = link.store.items(MISSION)
    m = link.gcs.mav
    bad = plan(m)[:2] + [m.mission_item_int_encode(1, 1, 2, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                                   mav.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, LAT, LON, NAN, 0)]
    seen = upload(link, bad)
    assert final_ack(seen) == mav.MAV_MISSION_INVALID_PARAM7
    assert "IGN MISSION_ITEM: Invalid item" in texts(seen)
    assert link.store.items(MISSION) is old and link.proto.state is State.IDLE


@pytest.mark.parametrize("mission_type, count", [(MISSION, 501), (FENCE, 65), (RALLY, 33)])
def test_too_many_items(link, mission_type, count):
    link.send(link.gcs.mav.mission_count_encode(1, 1, count, mission_type))
    assert final_ack(link.received()) == mav.MAV_MISSION_NO_SPACE
    assert link.proto.state is State.IDLE


def test_count_of_an_unknown_type_is_invalid(link):
    link.send(link.gcs.mav.mission_count_encode(1, 1, 1, mav.MAV_MISSION_TYPE_ALL))
    assert final_ack(link.received()) == mav.MAV_MISSION_INVALID


def test_count_zero_clears(link):
    upload(link, plan(link.gcs.mav))
    link.store.set_current(3)
    link.send(link.gcs.mav.mission_count_encode(1, 1, 0, MISSION))
    assert final_ack(link.received()) == mav.MAV_MISSION_ACCEPTED
    assert link.store.items(MISSION) == () and link.store.current_seq == 0


def test_fence_and_rally_uploads_leave_the_mission_alone(link):
    upload(link, plan(link.gcs.mav))
    assert final_ack(upload(link, fence_items(link.gcs.mav), FENCE)) == mav.MAV_MISSION_ACCEPTED
    assert len(link.store.items(FENCE)) == 3 and len(link.store.items(MISSION)) == 7
    back = download(link, FENCE)
    assert [body(m) for m in back] == [body(m) for m in fence_items(link.gcs.mav)]
    assert all(m.mission_type == FENCE for m in back)
    assert download(link, RALLY) == []


def test_fence_item_in_a_mission_is_an_error(link):
    items = fence_items(link.gcs.mav)
    for i in items:
        i.mission_type = MISSION
    assert final_ack(upload(link, items)) == mav.MAV_MISSION_ERROR


def test_item_of_another_type_during_upload(link):
    m = link.gcs.mav
    link.send(m.mission_count_encode(1, 1, 2, MISSION))
    link.received()
    link.send(fence_items(m)[0])
    assert final_ack(link.received()) == mav.MAV_MISSION_ERROR
    assert link.proto.state is State.GETLIST  # PX4 refuses the item and keeps waiting


def test_download_marks_the_current_item(link):
    upload(link, plan(link.gcs.mav))
    assert link.proto.set_current(5) == RESULT_ACCEPTED
    link.received()
    assert [m.current for m in download(link)] == [0, 0, 0, 0, 0, 1, 0]


# --- retries, timeouts, repeats -----------------------------------------------------------------

def test_request_retried_then_given_up(link):
    upload(link, plan(link.gcs.mav))
    old = link.store.items(MISSION)
    link.send(link.gcs.mav.mission_count_encode(1, 1, 3, MISSION), now=0)
    assert ids(link.received()) == [REQUEST_INT]
    sent_at = []
    for now in range(0, 5_200_000, 10_000):
        link.proto.tick(now)
        msgs = link.received()
        sent_at += [now for m in msgs if m.get_msgId() == REQUEST_INT]
        if texts(msgs):
            assert texts(msgs) == ["Operation timeout"] and ACK not in ids(msgs)
            break
    assert link.proto.state is State.IDLE
    # PX4: retry after more than 250 ms of silence (the first 10 ms tick past it), give up after 5 s
    assert sent_at == [260_000 * k for k in range(1, 20)] and now == 5_010_000
    assert link.store.items(MISSION) is old
    link.send(plan(link.gcs.mav)[0], now)  # too late
    msgs = link.received()
    assert final_ack(msgs) == mav.MAV_MISSION_ERROR and texts(msgs) == ["IGN MISSION_ITEM: No transfer"]


def test_items_keep_the_upload_alive(link):
    items = plan(link.gcs.mav)
    link.send(link.gcs.mav.mission_count_encode(1, 1, len(items), MISSION), now=0)
    link.send(link.gcs.mav.mission_ack_encode(1, 1, mav.MAV_MISSION_UNSUPPORTED, MISSION))
    link.received()
    for seq, item in enumerate(items):
        now = (seq + 1) * 4_000_000  # 28 s in all, 4 s between items
        link.proto.tick(now - 1)
        link.received()
        link.send(item, now)
    assert final_ack(link.received()) == mav.MAV_MISSION_ACCEPTED


def test_out_of_sequence_item_is_ignored(link):
    items = plan(link.gcs.mav)
    link.send(link.gcs.mav.mission_count_encode(1, 1, 3, MISSION))
    link.received()
    link.send(items[1])
    assert link.received() == [] and link.proto.state is State.GETLIST


def test_partner_cancels(link):
    link.send(link.gcs.mav.mission_count_encode(1, 1, 3, MISSION))
    link.send(link.gcs.mav.mission_ack_encode(1, 1, mav.MAV_MISSION_OPERATION_CANCELLED, MISSION))
    assert link.proto.state is State.IDLE and link.store.items(MISSION) == ()


def test_second_count_before_any_item_repeats_the_request(link):
    m = link.gcs.mav
    link.send(m.mission_count_encode(1, 1, 2, MISSION))
    link.send(m.mission_count_encode(1, 1, 2, MISSION))
    assert ids(link.received()) == [REQUEST, REQUEST] and link.proto.state is State.GETLIST


def test_second_count_during_an_upload_is_refused_and_the_upload_goes_on(link):
    m = link.gcs.mav
    items = plan(m)[:3]
    link.send(m.mission_count_encode(1, 1, 3, MISSION))
    link.send(items[0])
    link.received()
    link.send(m.mission_count_encode(1, 1, 5, MISSION))
    msgs = link.received()
    assert final_ack(msgs) == mav.MAV_MISSION_ERROR and texts(msgs) == ["WPM: REJ. CMD: Busy"]
    link.send(items[1])
    link.send(items[2])
    assert final_ack(link.received()) == mav.MAV_MISSION_ACCEPTED
    assert len(link.store.items(MISSION)) == 3


def test_another_partner_during_an_upload(link):
    m = link.gcs.mav
    other = Codec(254, 190)
    link.send(m.mission_count_encode(1, 1, 2, MISSION))
    link.received()
    link.send(other.mav.mission_count_encode(1, 1, 1, MISSION), gcs=other)
    (ack,) = link.received()
    assert ack.get_msgId() == ACK and ack.type == mav.MAV_MISSION_ERROR and ack.target_system == 254
    link.send(plan(other.mav)[0], gcs=other)
    assert texts(link.received()) == ["REJ. MIS ITEM: partner id mismatch"]
    assert link.proto.state is State.GETLIST


def test_last_item_again_after_the_ack_was_lost(link):
    items = plan(link.gcs.mav)
    upload(link, items)
    link.send(items[-1])
    assert final_ack(link.received()) == mav.MAV_MISSION_ACCEPTED


def test_download_request_again_and_unexpected(link):
    m = link.gcs.mav
    upload(link, plan(m))
    link.send(m.mission_request_list_encode(1, 1, MISSION))
    link.send(m.mission_request_int_encode(1, 1, 0, MISSION))
    link.send(m.mission_request_int_encode(1, 1, 0, MISSION))  # our item got lost
    assert ids(link.received()) == [COUNT, ITEM_INT, ITEM_INT]
    link.send(m.mission_request_int_encode(1, 1, 4, MISSION))
    msgs = link.received()
    assert final_ack(msgs) == mav.MAV_MISSION_ERROR and texts(msgs) == ["WPM: REJ. CMD: Req. WP was unexpected"]
    assert link.proto.state is State.IDLE


def test_download_times_out(link):
    link.send(link.gcs.mav.mission_request_list_encode(1, 1, MISSION), now=0)
    link.proto.tick(5_000_000)
    assert link.proto.state is State.SENDLIST
    link.proto.tick(5_000_001)
    assert texts(link.received()) == ["Operation timeout"] and link.proto.state is State.IDLE


def test_count_during_a_download_is_refused(link):
    upload(link, plan(link.gcs.mav))
    link.send(link.gcs.mav.mission_request_list_encode(1, 1, MISSION))
    link.received()
    link.send(link.gcs.mav.mission_count_encode(1, 1, 2, MISSION))
    assert final_ack(link.received()) == mav.MAV_MISSION_ERROR


# --- clear, current, reached --------------------------------------------------------------------

def test_clear_all(link):
    m = link.gcs.mav
    upload(link, plan(m))
    upload(link, fence_items(m), FENCE)
    link.send(m.mission_clear_all_encode(1, 1, MISSION))
    assert final_ack(link.received()) == mav.MAV_MISSION_ACCEPTED
    assert link.store.items(MISSION) == () and len(link.store.items(FENCE)) == 3
    link.send(m.mission_clear_all_encode(1, 1, mav.MAV_MISSION_TYPE_ALL))
    (ack,) = link.received()
    assert ack.type == mav.MAV_MISSION_ACCEPTED and ack.mission_type == mav.MAV_MISSION_TYPE_ALL
    assert link.store.items(FENCE) == ()


def test_clear_during_a_transfer_is_ignored(link):
    m = link.gcs.mav
    upload(link, plan(m))
    link.send(m.mission_count_encode(1, 1, 2, MISSION))
    link.received()
    link.send(m.mission_clear_all_encode(1, 1, MISSION))
    assert texts(link.received()) == ["WPM: IGN CLEAR CMD: Busy"] and len(link.store.items(MISSION)) == 7


def test_set_current(link):
    m = link.gcs.mav
    upload(link, plan(m))
    link.send(m.mission_set_current_encode(1, 1, 5))
    (current,) = link.received()
    assert current.get_msgId() == CURRENT and (current.seq, current.total) == (5, 7)
    assert link.store.current_seq == 5
    link.send(m.mission_set_current_encode(1, 1, 7))
    assert texts(link.received()) == ["WPM: WP CURR CMD: Not in list"] and link.store.current_seq == 5
    assert link.proto.set_current(7) == RESULT_FAILED and link.received() == []
    assert link.proto.set_current(1) == RESULT_ACCEPTED
    assert [(c.seq, c.total) for c in link.received()] == [(1, 7)]


def test_set_current_during_a_transfer_is_ignored(link):
    m = link.gcs.mav
    upload(link, plan(m))
    link.send(m.mission_request_list_encode(1, 1, MISSION))
    link.received()
    link.send(m.mission_set_current_encode(1, 1, 3))
    assert texts(link.received()) == ["WPM: IGN WP CURR CMD: Busy"] and link.store.current_seq == 0


def test_current_and_reached_messages(link):
    empty = link.proto.current_message()
    assert (empty.seq, empty.total, empty.mission_state) == (0, 0xFFFF, mav.MISSION_STATE_NO_MISSION)
    upload(link, plan(link.gcs.mav))
    current = link.proto.current_message()
    assert (current.total, current.mission_state) == (7, mav.MISSION_STATE_NOT_STARTED)
    active = link.proto.current_message(mav.MISSION_STATE_ACTIVE, 1)
    assert (active.mission_state, active.mission_mode) == (mav.MISSION_STATE_ACTIVE, 1)
    assert link.proto.reached(4).seq == 4


# --- addressing ---------------------------------------------------------------------------------

@pytest.mark.parametrize("target, handled", [
    ((1, 1), True), ((1, 0), True), ((1, mav.MAV_COMP_ID_MISSIONPLANNER), True),
    ((0, 0), False), ((2, 1), False), ((1, 2), False),
])
def test_addressing(link, target, handled):
    assert link.send(link.gcs.mav.mission_request_list_encode(*target, MISSION)) is handled
    assert (link.proto.state is State.SENDLIST) is handled


def test_other_messages_are_not_handled(link):
    assert not link.send(link.gcs.mav.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_MISSION_CURRENT, 0,
                                                          1, 0, 0, 0, 0, 0, 0))
