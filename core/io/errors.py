"""Import problems: one error naming the file (and message or frame) and what is wrong."""

from __future__ import annotations

from collections import Counter


class ImportProblem(ValueError):
    """A source that cannot be imported at all (wrong type, unreadable, no frames)."""

    def __init__(self, source, problem: str):
        self.source = str(source)
        self.problem = problem
        super().__init__(f"{self.source}: {problem}")


class FrameSkip(ValueError):
    """One message or file that cannot become a frame; the import goes on without it."""


class SkipReport:
    """What an import skipped, by reason, with the first few examples."""

    def __init__(self):
        self.counts: Counter[str] = Counter()
        self.examples: list[str] = []

    def add(self, where: str, reason: str) -> None:
        self.counts[reason] += 1
        if len(self.examples) < 10:
            self.examples.append(f"{where}: {reason}")

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def to_dict(self) -> dict:
        return {"skipped": self.total, "reasons": dict(self.counts), "examples": self.examples}
