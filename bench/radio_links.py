"""Cost of one radio propagation table (`python -m bench.radio_links`).

Builds the default scene (terrain and cave), places N Cobot bodies (the spawn rows, and for the
second layout half of them strung along the cave every 20 m), then times what the simulator does
every SIM_RADIO_PERIOD: antenna points, one line-of-sight batch, the model, the SS_RADIO_LINK
datagram. A benchmark, not a test: it prints numbers and asserts nothing.
"""

from __future__ import annotations

import argparse
import time

from fsw.core.keys import SIM_SYSID
from fsw.core.mavlink import Codec
from fsw.core.params import ParamStore
from sim_bridge.bridge import spawn_point
from sim_bridge.params import ALL
from sim_bridge.radio_links import RadioLinks
from sim_bridge.radio_model import RadioModel, encode_links, pairs
from sim_bridge.scene import build_scene

BODY_UP = 0.1  # a Cobot resting on the ground: its centre is half its 0.2 m height up


def layouts(scene, cobots: int) -> dict[str, dict[int, tuple[float, float, float]]]:
    on_pad = {k: (*spawn_point(k), BODY_UP) for k in range(1, cobots + 1)}
    chain = dict(on_pad)
    for i, k in enumerate(range(1, cobots // 2 + 1)):
        chain[k] = scene.cave.world(5.0 + 20.0 * i, 0.0, 1.5)
    return {"pad": on_pad, "pad+cave": chain}


def _per_call_ms(fn, repeats: int) -> float:
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats * 1e3


def measure(links: RadioLinks, codec: Codec, bodies, repeats: int) -> tuple[float, float, int, int]:
    """(ms per table, ms of the ray batch alone, links, datagram bytes)."""
    nodes = links.antennas(bodies)
    segments = [(nodes[a], nodes[b]) for a, b in pairs(nodes)]
    datagram_ms = _per_call_ms(lambda: encode_links(codec, 0, links.table(bodies)), repeats)
    ray_ms = _per_call_ms(lambda: links.world.line_of_sight(segments), repeats)
    table = links.table(bodies)
    return datagram_ms, ray_ms, len(table), len(encode_links(codec, 0, table))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cobots", type=int, nargs="+", default=[4, 16, 48, 100])
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    params = ParamStore(ALL)
    scene = build_scene(params, 1.0 / params["SIM_RATE"])
    links = RadioLinks(scene.world, RadioModel(params), scene.cave, (0.0, 0.0, params["SIM_RADIO_HB_H"]), BODY_UP)
    codec = Codec(SIM_SYSID, 0)
    print(f"{'cobots':>6} {'layout':>9} {'pairs':>6} {'links':>6} {'bytes':>7} {'ms/table':>9} {'ms rays':>8}")
    for n in args.cobots:
        for name, bodies in layouts(scene, n).items():
            ms, ray_ms, count, size = measure(links, codec, bodies, args.repeats)
            print(f"{n:>6} {name:>9} {(n + 1) * n // 2:>6} {count:>6} {size:>7} {ms:>9.3f} {ray_ms:>8.3f}")
    scene.world.close()


if __name__ == "__main__":
    main()
