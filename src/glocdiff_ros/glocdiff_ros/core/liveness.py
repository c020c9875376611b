"""Whether a watched publisher (the policy's plans, the localization's poses) is lost.

DDS liveliness events say when a publisher stops asserting itself within its lease: that is
how a killed or frozen process is noticed at once. They are not enough to say it is back:
Fast DDS can leave one of a topic's readers without the event (eProsima/Fast-DDS#4610), and
a controller or navigator that never hears it would hold the robot for ever after a respawn.
So being back is also proven by a message stamped after the loss (the process ran since), or
by a publisher on the topic that the graph did not have at the loss (a respawned process has
new endpoint ids; a frozen one keeps its old ones)."""
from __future__ import annotations

import math
from typing import Callable, Hashable, Iterable


class PublisherLiveness:
    """`publishers()` lists the topic's publisher ids now (endpoint GIDs). Times are the
    caller's clock in seconds; the methods return "lost" or "back" on a change, else None."""

    def __init__(self, publishers: Callable[[], Iterable[Hashable]], poll_period: float = 0.25):
        self.publishers = publishers
        self.poll_period = float(poll_period)
        self.seen = False            # a loss is a publisher seen alive that stopped
        self.lost_since = None       # the caller's clock when the loss was heard; None: not lost
        self._at_loss: frozenset = frozenset()
        self._next_poll = -math.inf

    @property
    def lost(self) -> bool:
        return self.lost_since is not None

    def liveliness(self, alive_count: int, now: float):
        """A liveliness event. One saying none is alive before any was seen is a writer just
        matched, not yet asserted: not a loss."""
        if alive_count > 0:
            self.seen = True
            return self._back() if self.lost else None
        if not self.seen or self.lost:
            return None
        self.lost_since = float(now)
        self._at_loss = frozenset(self.publishers())
        self._next_poll = float(now) + self.poll_period
        return "lost"

    def message(self, stamp: float):
        """A message heard: the publisher is alive (events may come late and merged), and back
        when the message was made after the loss (an older one was queued before it)."""
        self.seen = True
        if self.lost and stamp > self.lost_since:
            return self._back()
        return None

    def poll(self, now: float):
        """While lost, at most every poll_period: back when the graph holds a publisher it did
        not hold at the loss."""
        if not self.lost:
            return None
        if self._next_poll - self.poll_period <= now < self._next_poll:
            return None              # polled lately (a clock gone back polls at once)
        self._next_poll = now + self.poll_period
        if frozenset(self.publishers()) - self._at_loss:
            return self._back()
        return None

    def _back(self):
        self.lost_since, self._at_loss = None, frozenset()
        return "back"

