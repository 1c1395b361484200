"""Assembling engine cycles from per-cycle topics (no ROS needed).

Every per-cycle topic carries exactly one message per cycle, so cycle k is the k-th message of
each topic, whatever order the topics' messages arrive in (docs/topics.md). A topic may be
declared with a lag: with lag 1 its k-th message belongs to cycle k + 1 (the adaptive controller
needs the CA50 of the previous cycle before it commands the next one); for the first ``lag``
cycles such a topic contributes None.
"""

from __future__ import annotations

from collections import deque


class CycleAssembler:
    """Collects values per topic and releases complete cycles in order.

    >>> a = CycleAssembler(["/x", "/y"])
    >>> a.add("/y", 2.0), a.add("/x", 1.0)
    ([], [(0, {'/x': 1.0, '/y': 2.0})])
    """

    def __init__(self, topics, lags: dict | None = None):
        self.lags = {t: 0 for t in topics}
        self.lags.update(lags or {})
        self._queues = {t: deque() for t in self.lags}
        self._order = tuple((t, self._queues[t], self.lags[t]) for t in self.lags)
        self._empty = len(self._queues)   # how many queues hold no value
        self._max_lag = max(self.lags.values(), default=0)
        self.next_cycle = 0

    @property
    def topics(self):
        """The topics whose messages make up a cycle."""
        return tuple(self.lags)

    def add(self, topic: str, value) -> list[tuple[int, dict]]:
        """Queue a value; return the cycles completed by it as (index, {topic: value}).

        Only a value that fills an empty queue can complete a cycle: into a queue that already
        holds values it is queued at once. Once past the lagged topics' first cycles, a cycle
        is complete when no queue is empty (a count kept as values come and go).
        """
        queue = self._queues[topic]
        queue.append(value)
        if len(queue) > 1:
            return []
        self._empty -= 1
        done = []
        while True:
            k = self.next_cycle
            if k >= self._max_lag:
                if self._empty:
                    return done
            elif any(k >= lag and not q for _, q, lag in self._order):
                return done
            values = {}
            for t, q, lag in self._order:
                if k >= lag:
                    values[t] = q.popleft()
                    if not q:
                        self._empty += 1
                else:
                    values[t] = None
            self.next_cycle += 1
            done.append((k, values))
