"""Whether a watched publisher (the policy's plans, the localization's poses) is lost.

DDS liveliness events say when a publisher stops asserting itself within its lease: that is
how a killed or frozen process is noticed at once. They are not enough to say it is back:
Fast DDS can leave one of a topic's readers without the event (eProsima/Fast-DDS#4610), and
a controller or navigator that never hears it would hold the robot for ever after a respawn.
So being back is also proven by a message stamped after the loss (the process ran since; the
stamps and the caller's clock must agree to well within the lease, as one host's or one
/clock's do), or by a publisher on the topic, from a node of the same name, that the graph did
not have at the loss (a respawned process has new endpoint ids; a frozen one keeps its old
ones; a bag player or a test peer is another node)."""
from __future__ import annotations

import math
import time
from typing import Callable, Hashable, Iterable, Tuple

Endpoint = Tuple[Hashable, str]     # (endpoint id, its node's full name)


class PublisherLiveness:
    """`publishers()` lists the topic's publishers now, as (endpoint id, node name). Times
    passed in are the caller's clock in seconds (as its messages are stamped); the graph is
    polled on `steady` time. The methods return "lost" or "back" on a change, else None."""

    def __init__(self, publishers: Callable[[], Iterable[Endpoint]], poll_period: float = 0.25,
                 steady: Callable[[], float] = time.monotonic):
        self.publishers = publishers
        self.poll_period = float(poll_period)
        self.steady = steady
        self.seen = False            # a loss is a publisher seen alive that stopped
        self.lost_since = None       # the caller's clock when the loss was heard; None: not lost
        self._ids_at_loss: frozenset = frozenset()
        self._names: set = set()     # the nodes that published it while it was alive
        self._next_poll = -math.inf

    @property
    def lost(self) -> bool:
        return self.lost_since is not None

    def liveliness(self, alive_count: int, alive_count_change: int, now: float):
        """A liveliness event. Only a drop in the alive count to none is a loss: a writer that
        has just matched is reported not alive until it first asserts itself."""
        if alive_count > 0:
            self.seen = True
            self._names |= {name for _, name in self.publishers()}
            return self._back() if self.lost else None
        if not self.seen or self.lost or alive_count_change >= 0:
            return None
        endpoints = list(self.publishers())
        self.lost_since = float(now)
        self._ids_at_loss = frozenset(i for i, _ in endpoints)
        self._names |= {name for _, name in endpoints}
        self._next_poll = self.steady() + self.poll_period
        return "lost"

    def message(self, stamp: float):
        """A message heard: the publisher is alive (events may come late and merged), and back
        when the message was made after the loss (an older one was queued before it)."""
        self.seen = True
        if self.lost and stamp > self.lost_since:
            return self._back()
        return None

    def poll(self):
        """While lost, at most every poll_period: back when the graph holds a publisher of a
        node that published it before, which it did not hold at the loss."""
        if not self.lost or self.steady() < self._next_poll:
            return None
        self._next_poll = self.steady() + self.poll_period
        if any(i not in self._ids_at_loss and name in self._names for i, name in self.publishers()):
            return self._back()
        return None

    def _back(self):
        self.lost_since, self._ids_at_loss = None, frozenset()
        return "back"
