"""Whose code runs, for the log records of a process that runs several nodes (a Cobot host).

Compiled with the hot modules (`build_native.py`): a host enters one context per Cobot twice a
step, and an interpreted `__enter__` and `__exit__` cost more than the rest of the bookkeeping.
"""

from __future__ import annotations

import contextvars

running_node: contextvars.ContextVar[str] = contextvars.ContextVar("running_node", default="")


class logging_as:
    """Records logged inside the block are `node`'s (and go to its own log file too)."""

    def __init__(self, node: str) -> None:
        self.node = node
        self._token: contextvars.Token[str] | None = None

    def __enter__(self) -> None:
        self._token = running_node.set(self.node)

    def __exit__(self, *exc: object) -> None:
        if self._token is not None:
            running_node.reset(self._token)
            self._token = None
