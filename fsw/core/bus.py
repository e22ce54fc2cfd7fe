"""The in-process topic bus, a small uORB: one latest value per topic plus change callbacks.

Components never call each other; they publish typed messages on topics and read the latest
value of the topics they need. Callbacks run synchronously at publish time, which is what lets
the 250 Hz control chain run as one event-driven pass per simulation step with no queues.
"""

from __future__ import annotations

from typing import Callable, Generic, TypeVar

T = TypeVar("T")


class Topic(Generic[T]):
    __slots__ = ("name", "latest", "generation", "_callbacks")

    def __init__(self, name: str, initial: T):
        self.name = name
        self.latest: T = initial
        self.generation = 0
        self._callbacks: list[Callable[[T], None]] = []

    def publish(self, value: T) -> None:
        self.latest = value
        self.generation += 1
        for callback in self._callbacks:
            callback(value)

    def subscribe(self, callback: Callable[[T], None]) -> None:
        self._callbacks.append(callback)
