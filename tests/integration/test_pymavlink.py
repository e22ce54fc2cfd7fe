"""pymavlink scripts against the swarm: the parameter protocol and a refused arming."""

from __future__ import annotations

import os
import struct
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from tests.integration.conftest import LOW_BATTERY_SYSID  # noqa: E402
from tests.integration.ground import int_wire  # noqa: E402

pytestmark = pytest.mark.integration


def wire_to_int(value: float) -> int:
    return struct.unpack("<i", struct.pack("<f", value))[0]


def connect(port: int, sysid: int):
    conn = mavutil.mavlink_connection(f"udpin:0.0.0.0:{port}", source_system=255, source_component=190)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=1)
        if hb is not None and hb.get_srcSystem() == sysid:
            return conn
    conn.close()
    raise AssertionError(f"no heartbeat from system {sysid} on {port}")


def param_exchange(conn, send, name: str, timeout: float = 10.0, resend_s: float = 1.0):
    """`send()` (a PARAM_SET or PARAM_REQUEST_READ) until a PARAM_VALUE for `name` comes back: the
    radio may lose the request or its answer, so a ground script resends, as QGroundControl does."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        send()
        try:
            return wait_param(conn, name, min(resend_s, deadline - time.monotonic()))
        except AssertionError:
            pass
    raise AssertionError(f"no PARAM_VALUE for {name} within {timeout} s")


def set_param(conn, sysid: int, name: str, value: float, param_type: int):
    return param_exchange(conn, lambda: conn.mav.param_set_send(sysid, 1, name.encode(), value, param_type), name)


def read_param(conn, sysid: int, name: str):
    return param_exchange(conn, lambda: conn.mav.param_request_read_send(sysid, 1, name.encode(), -1), name)


def wait_param(conn, name: str, timeout: float = 5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        msg = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
        if msg is not None and msg.param_id == name:
            return msg
    raise AssertionError(f"no PARAM_VALUE for {name}")


def test_param_set_and_read_back(swarm):
    conn = connect(14541, 2)
    try:
        real32, int32 = mavutil.mavlink.MAV_PARAM_TYPE_REAL32, mavutil.mavlink.MAV_PARAM_TYPE_INT32
        assert set_param(conn, 2, "MPC_XY_CRUISE", 1.25, real32).param_value == pytest.approx(1.25)
        assert read_param(conn, 2, "MPC_XY_CRUISE").param_value == pytest.approx(1.25)
        # integers travel bytewise, as PX4 encodes them
        echoed = set_param(conn, 2, "BAT1_N_CELLS", int_wire(4), int32)
        assert echoed.param_type == int32
        assert wire_to_int(echoed.param_value) == 4
        # out of range: refused, the unchanged value comes back
        assert set_param(conn, 2, "MIS_TAKEOFF_ALT", 500.0, real32).param_value == pytest.approx(2.5)
    finally:
        set_param(conn, 2, "MPC_XY_CRUISE", 1.7, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        set_param(conn, 2, "BAT1_N_CELLS", int_wire(3), mavutil.mavlink.MAV_PARAM_TYPE_INT32)
        conn.close()


def test_arming_with_low_battery_is_denied_with_reason(swarm):
    sysid = LOW_BATTERY_SYSID
    conn = connect(14539 + sysid, sysid)
    try:
        ack = text = None
        deadline = time.monotonic() + 10
        resend = 0.0
        while time.monotonic() < deadline and (ack is None or text is None):
            if time.monotonic() >= resend:  # until both answers are in: the radio may lose either
                conn.mav.command_long_send(sysid, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
                resend = time.monotonic() + 2.0
            msg = conn.recv_match(type=["COMMAND_ACK", "STATUSTEXT"], blocking=True, timeout=0.5)
            if msg is None:
                continue
            if msg.get_type() == "COMMAND_ACK" and msg.command == mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
                ack = msg
            elif msg.get_type() == "STATUSTEXT" and "Arming denied" in msg.text:
                text = msg
        assert ack is not None and ack.result == mavutil.mavlink.MAV_RESULT_TEMPORARILY_REJECTED  # as PX4 answers
        assert text is not None and "low battery" in text.text
        assert text.severity == mavutil.mavlink.MAV_SEVERITY_CRITICAL
        hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=3)
        assert hb is not None and not hb.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    finally:
        conn.close()
