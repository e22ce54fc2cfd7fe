"""A node's bundle store: SQLite (WAL) in the run folder, so that what a node acknowledged
survives its being killed at any moment.

Every change is one transaction, committed before the call returns: the agent acknowledges a
bundle to the previous hop only after `add` returned, so a node killed at any moment has every
bundle it acknowledged. A byte quota refuses a bundle that does not fit (`QuotaFull`, for the
agent to answer with a status report) instead of dropping anything silently. Ids of the bundles
this node has handled (delivered, or forwarded and released) are kept until those bundles would
have expired, so a copy that arrives again is recognised as a duplicate (`add` returns False).
"""

from __future__ import annotations

import sqlite3
from dataclasses import dataclass
from pathlib import Path

from fsw.dtn.bundle import Bundle, BundleId

SCHEMA = (
    "CREATE TABLE IF NOT EXISTS bundles (key TEXT PRIMARY KEY, destination TEXT NOT NULL, size INTEGER NOT NULL,"
    " received_ms INTEGER NOT NULL, expires_ms INTEGER NOT NULL, copies INTEGER NOT NULL, data BLOB NOT NULL)",
    "CREATE INDEX IF NOT EXISTS bundles_by_expiry ON bundles (expires_ms)",
    "CREATE TABLE IF NOT EXISTS seen (key TEXT PRIMARY KEY, expires_ms INTEGER NOT NULL)",
)


class QuotaFull(Exception):
    """The bundle does not fit in what is left of the node's quota."""


def bundle_key(bundle_id: BundleId) -> str:
    """A bundle id as the store's key: source, creation time and sequence, fragment offset and length."""
    offset = "" if bundle_id.fragment_offset is None else str(bundle_id.fragment_offset)
    length = "" if bundle_id.fragment_length is None else str(bundle_id.fragment_length)
    return f"{bundle_id.source.uri} {bundle_id.creation.time} {bundle_id.creation.sequence} {offset} {length}"


@dataclass(frozen=True)
class Held:
    """A stored bundle's bookkeeping (the bundle itself is `BundleStore.data(key)`)."""
    key: str
    destination: str
    size: int
    received_ms: int
    expires_ms: int
    copies: int  # spray-and-wait: copies this node may still hand out (1: wait for the destination)


@dataclass(frozen=True)
class StoreStats:
    bundles: int
    bytes: int
    quota: int


class BundleStore:
    def __init__(self, path: Path | str, quota_bytes: int):
        """`path` ":memory:" keeps nothing across restarts (tests of the logic above it)."""
        if quota_bytes <= 0:
            raise ValueError(f"quota {quota_bytes}: must be positive")
        self.quota = quota_bytes
        self._db = sqlite3.connect(str(path), isolation_level=None)  # transactions are explicit
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=FULL")  # a commit is on disk when it returns
        with self._transaction():
            for statement in SCHEMA:
                self._db.execute(statement)
        self._bytes = self._db.execute("SELECT COALESCE(SUM(size), 0) FROM bundles").fetchone()[0]

    def _transaction(self):
        return _Transaction(self._db)

    def add(self, bundle: Bundle, data: bytes, received_ms: int, expires_ms: int, copies: int = 1) -> bool:
        """Store a received or created bundle, committed on return; False (nothing stored) when it
        is held already or was handled before. QuotaFull when it does not fit."""
        key = bundle_key(bundle.id)
        if self.holds(key) or self.seen(key):
            return False
        if self._bytes + len(data) > self.quota:
            raise QuotaFull(f"{len(data)} bytes do not fit: {self._bytes} of {self.quota} in use")
        with self._transaction():
            self._db.execute("INSERT INTO bundles VALUES (?, ?, ?, ?, ?, ?, ?)",
                             (key, bundle.primary.destination.uri, len(data), received_ms, expires_ms, copies, data))
        self._bytes += len(data)
        return True

    def release(self, key: str, remember_until_ms: int | None = None) -> None:
        """Remove a bundle (delivered, handed on for good, expired, deleted); with
        `remember_until_ms`, its id is kept until then so that a copy arriving later is a duplicate."""
        with self._transaction():
            size = self._db.execute("SELECT size FROM bundles WHERE key = ?", (key,)).fetchone()
            self._db.execute("DELETE FROM bundles WHERE key = ?", (key,))
            if remember_until_ms is not None:
                self._db.execute("INSERT OR REPLACE INTO seen VALUES (?, ?)", (key, remember_until_ms))
        if size is not None:
            self._bytes -= size[0]

    def remember(self, key: str, until_ms: int) -> None:
        """Note a bundle handled without storing it (delivered here on arrival): a later copy is a duplicate."""
        with self._transaction():
            self._db.execute("INSERT OR REPLACE INTO seen VALUES (?, ?)", (key, until_ms))

    def known(self) -> list[str]:
        """The keys of every bundle held or handled (a summary vector's content)."""
        return [row[0] for row in self._db.execute("SELECT key FROM bundles UNION SELECT key FROM seen")]

    def set_copies(self, key: str, copies: int) -> None:
        with self._transaction():
            self._db.execute("UPDATE bundles SET copies = ? WHERE key = ?", (copies, key))

    def holds(self, key: str) -> bool:
        return self._db.execute("SELECT 1 FROM bundles WHERE key = ?", (key,)).fetchone() is not None

    def seen(self, key: str) -> bool:
        return self._db.execute("SELECT 1 FROM seen WHERE key = ?", (key,)).fetchone() is not None

    def data(self, key: str) -> bytes:
        row = self._db.execute("SELECT data FROM bundles WHERE key = ?", (key,)).fetchone()
        if row is None:
            raise KeyError(key)
        return row[0]

    def entry(self, key: str) -> Held:
        row = self._db.execute("SELECT key, destination, size, received_ms, expires_ms, copies FROM bundles"
                               " WHERE key = ?", (key,)).fetchone()
        if row is None:
            raise KeyError(key)
        return Held(*row)

    def held(self) -> list[Held]:
        """Every stored bundle, oldest first."""
        rows = self._db.execute("SELECT key, destination, size, received_ms, expires_ms, copies FROM bundles"
                                " ORDER BY received_ms, key")
        return [Held(*row) for row in rows]

    def keys_from(self, prefix: str) -> list[str]:
        """The keys of the stored bundles that start with `prefix` (the fragments of one bundle)."""
        rows = self._db.execute("SELECT key FROM bundles WHERE substr(key, 1, ?) = ? ORDER BY key", (len(prefix), prefix))
        return [row[0] for row in rows]

    def expired(self, now_ms: int) -> list[Held]:
        """The stored bundles whose lifetime has run out by `now_ms` (for the agent to delete and report)."""
        rows = self._db.execute("SELECT key, destination, size, received_ms, expires_ms, copies FROM bundles"
                                " WHERE expires_ms <= ? ORDER BY expires_ms, key", (now_ms,))
        return [Held(*row) for row in rows]

    def forget(self, now_ms: int) -> None:
        """Drop the ids of handled bundles that could no longer arrive (their lifetime is over)."""
        with self._transaction():
            self._db.execute("DELETE FROM seen WHERE expires_ms <= ?", (now_ms,))

    def stats(self) -> StoreStats:
        count = self._db.execute("SELECT COUNT(*) FROM bundles").fetchone()[0]
        return StoreStats(count, self._bytes, self.quota)

    def close(self) -> None:
        self._db.close()


def open_store(run_dir: Path | None, node: str, quota_bytes: int) -> BundleStore:
    """A node's store, `dtn/<node>.sqlite` in the run folder (in memory without one)."""
    if run_dir is None:
        return BundleStore(":memory:", quota_bytes)
    (run_dir / "dtn").mkdir(parents=True, exist_ok=True)
    return BundleStore(run_dir / "dtn" / f"{node}.sqlite", quota_bytes)


class _Transaction:
    """BEGIN IMMEDIATE ... COMMIT, ROLLBACK on an exception: one change, all or nothing."""

    def __init__(self, db: sqlite3.Connection):
        self._db = db

    def __enter__(self) -> None:
        self._db.execute("BEGIN IMMEDIATE")

    def __exit__(self, kind, value, traceback) -> None:
        self._db.execute("ROLLBACK" if kind is not None else "COMMIT")
