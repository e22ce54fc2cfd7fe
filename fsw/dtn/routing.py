"""Which stored bundles go to a contact, and how many copies with them: epidemic routing with
summary vectors, and binary spray-and-wait. Pure decisions on plain data; the agent acts on them.

A summary vector is what a node holds or has handled, as 8-byte digests of bundle keys (a key is
some 60 bytes; a thousand bundles summarise in 8 kB). Epidemic hands every bundle a contact lacks
to it and keeps its own copy; spray-and-wait starts a bundle with SPRAY_COPIES copies, hands half
of what it holds to each contact that lacks it, and with one copy left waits to meet the
destination itself.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Iterable

from fsw.dtn.bundle import node_of
from fsw.dtn.store import Held

EPIDEMIC, SPRAY = "epidemic", "spray"
MODES = (EPIDEMIC, SPRAY)
DIGEST_BYTES = 8
SPRAY_COPIES = 8


def digest(key: str) -> bytes:
    return hashlib.blake2b(key.encode(), digest_size=DIGEST_BYTES).digest()


def encode_summary(keys: Iterable[str]) -> bytes:
    return b"".join(sorted(digest(k) for k in keys))


def decode_summary(data: bytes) -> frozenset[bytes]:
    if len(data) % DIGEST_BYTES:
        raise ValueError(f"summary vector of {len(data)} bytes: not a whole number of {DIGEST_BYTES}-byte digests")
    return frozenset(data[i:i + DIGEST_BYTES] for i in range(0, len(data), DIGEST_BYTES))


@dataclass(frozen=True)
class Handover:
    """Send bundle `key` to the contact, and with it `copies` of the copies this node holds."""
    key: str
    copies: int


def destination_node(held: Held) -> str:
    return node_of(held.destination)


def handovers(mode: str, held: Iterable[Held], peer: str, peer_has: frozenset[bytes]) -> list[Handover]:
    """What to send a contact, oldest first: the bundles it does not have (by its summary vector)
    that the routing mode hands it. A contact that is a bundle's destination always gets it."""
    out = []
    for h in held:
        if digest(h.key) in peer_has:
            continue
        if destination_node(h) == peer:
            out.append(Handover(h.key, h.copies))
        elif mode == EPIDEMIC:
            out.append(Handover(h.key, 1))
        elif h.copies > 1:
            out.append(Handover(h.key, h.copies // 2))
    return out


def copies_left(mode: str, held: Held, given: int, to_destination: bool) -> int:
    """The copies a node holds after a contact took `given` of them: none once the destination has
    the bundle (it is delivered); epidemic keeps its copy for the next contact."""
    if to_destination:
        return 0
    if mode == EPIDEMIC:
        return held.copies
    return max(held.copies - given, 0)
