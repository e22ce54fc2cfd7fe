"""The gateway's routing of ground frames onto the radio (no sockets: frames handed in directly)."""

from types import SimpleNamespace

from fsw.core.keys import HOMEBASE_SYSID
from fsw.core.mavlink import Codec, DatagramParser
from fsw.core.radio import BROADCAST
from fsw.homebase.gateway import Gateway, radio_destination

LINK = SimpleNamespace(name="api-0")


def frames(codec: Codec, *msgs) -> list:
    return DatagramParser().parse(codec.encode_all(msgs))


def gateway():
    sent, local = [], []
    g = Gateway(lambda data, dst: sent.append((dst, DatagramParser().parse(data))), lambda link, msg: local.append(msg))
    g.cobots.update({1, 2, 41})
    return g, sent, local


def test_ground_frames_go_to_their_cobot_or_to_all():
    g, sent, local = gateway()
    gcs = Codec(255, 190)
    g.from_ground(LINK, frames(gcs, gcs.mav.heartbeat_encode(6, 8, 0, 0, 0),
                               gcs.mav.command_long_encode(2, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)))
    assert [(dst, [m.get_type() for m in msgs]) for dst, msgs in sent] == [
        (BROADCAST, ["HEARTBEAT"]), (2, ["COMMAND_LONG"])]
    assert len(local) == 2 and g.looped == 0
    assert radio_destination(frames(gcs, gcs.mav.command_long_encode(9, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))[0],
                             g.cobots) is None  # a system the swarm does not have


def test_the_swarms_own_frames_coming_back_are_dropped_and_counted():
    """Instance 40's API link sends to 14580, instance 0's own port: Cobot 41's telemetry arrives
    there as if from the ground, and must not go out to every Cobot."""
    g, sent, local = gateway()
    for sysid in (41, HOMEBASE_SYSID):
        cobot = Codec(sysid, 1)
        g.from_ground(LINK, frames(cobot, cobot.mav.attitude_encode(0, 0, 0, 0, 0, 0, 0)))
    assert sent == [] and local == []
    assert g.looped == 2 and g.dropped == 2
