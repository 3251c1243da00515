"""What a node tells about bad input: each distinct problem logged once, all counted (ROS-free;
the nodes put the counts in ``/diagnostics``)."""
from __future__ import annotations


class ProblemLog:
    """Logs each distinct problem once, counts all occurrences, remembers the last one."""

    def __init__(self, logger) -> None:
        self._logger = logger
        self.counts: dict[str, int] = {}
        self.last = ''

    def report(self, key: str, message: str) -> None:
        if key not in self.counts:
            self._logger.warning(f'{message} (logged once; counted in /diagnostics)')
        self.counts[key] = self.counts.get(key, 0) + 1
        self.last = message
