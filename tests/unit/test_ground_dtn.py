"""`shapeshifter dtn status|send|ls`: their tables, and their arguments."""

import pytest

from fsw.cli import main
from fsw.core.mavlink import Codec, DatagramParser
from ground.dtn import held_table, status_table

CODEC = Codec(1, 1)


def status(stored=0, stored_bytes=0, quota=64 << 20, created=0, delivered=0, contacts=2):
    msg = CODEC.mav.ss_dtn_status_encode(1_000_000, stored, stored_bytes, quota, created, delivered, 3, 0, 1, 0, contacts)
    return DatagramParser().parse(CODEC.encode(msg))[0]


def test_a_row_per_node_cobots_by_system_id_then_the_others():
    rows = status_table({"homebase": status(5, 5_000_000), "cobot-10": status(), "cobot-2": status(created=7)})
    assert rows[0].split()[:4] == ["node", "stored", "MB", "quota"]
    assert [r.split()[0] for r in rows[1:]] == ["cobot-2", "cobot-10", "homebase"]
    assert rows[3].split()[1:4] == ["5", "5.00", "7.5%"]  # 5 MB of a 64 MiB quota
    assert rows[1].split()[4] == "7"


@pytest.mark.parametrize("argv", [["dtn"], ["dtn", "status", "--wait", "0"], ["dtn", "status", "--wait", "x"],
                                  ["dtn", "send"], ["dtn", "status", "--swarm", "bad/name"], ["dtn", "ls"],
                                  ["dtn", "send", "dtn://earth/x"], ["dtn", "ls", "cobot-200"]])
def test_bad_arguments_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    assert capsys.readouterr().err


def test_ls_prints_a_row_per_held_bundle():
    rows = held_table([{"id": "dtn://cobot-5/lab 1136073600000 0  ", "destination": "dtn://earth/science", "bytes": 120,
                        "copies": 1, "expires_ms": 1136077200000, "received_ms": 1136073600000}])
    assert rows[0].split()[:3] == ["bundle", "id", "destination"]
    assert rows[1].split() == ["dtn://cobot-5/lab", "1136073600000", "0", "dtn://earth/science", "120", "1", "1136077200.0"]
