"""What Earth received, kept under the run folder: one file per bundle delivered, named by its
id, and beside it a JSON record (source, destination, when it was created and when it arrived,
DTN times in ms), both written whole or not at all (a temporary file renamed), so a delivery
repeated after a crash rewrites the same two files and a reader never sees half of one.

Layout: `<root>/<service>/<source node>/<creation ms>-<sequence>[-<fragment offset>].bin` and
`.json`; administrative records (status reports for Earth's own bundles) under `reports/`.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

from fsw.dtn.bundle import Bundle, BundleFlag, node_of


@dataclass(frozen=True)
class Record:
    source: str
    destination: str
    created_ms: int
    sequence: int
    arrived_ms: int
    bytes: int
    file: str  # the payload's file, relative to the archive's root


def _write_whole(path: Path, data: bytes) -> None:
    part = path.with_suffix(path.suffix + ".part")
    with open(part, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(part, path)


class Archive:
    def __init__(self, root: Path):
        self.root = root

    def put(self, bundle: Bundle, arrived_ms: int) -> Record:
        p = bundle.primary
        service = "reports" if p.flags & BundleFlag.ADMIN_RECORD else (p.destination.service or "node")
        name = f"{p.creation.time}-{p.creation.sequence}" + ("" if p.fragment_offset is None else f"-{p.fragment_offset}")
        folder = self.root / service / (node_of(p.source) or "none")
        folder.mkdir(parents=True, exist_ok=True)
        record = Record(str(p.source), str(p.destination), p.creation.time, p.creation.sequence, arrived_ms,
                        len(bundle.payload), str((folder / f"{name}.bin").relative_to(self.root)))
        _write_whole(folder / f"{name}.bin", bundle.payload)
        _write_whole(folder / f"{name}.json", json.dumps(asdict(record)).encode())
        return record

    def records(self, service: str | None = None) -> list[Record]:
        """Every record (of one service), oldest first."""
        base = self.root / service if service else self.root
        found = [Record(**json.loads(path.read_text())) for path in base.glob("**/*.json")] if base.is_dir() else []
        return sorted(found, key=lambda r: (r.created_ms, r.sequence, r.source))
