"""Import problems: one error naming the file (and message or frame) and what is wrong."""

from __future__ import annotations

from collections import Counter

from ..errors import InputError


class ImportProblem(InputError):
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
        self.fixed: Counter[str] = Counter()         # kept, but changed on the way in (a zero stamp replaced)
        self.examples: list[str] = []
        self.warnings: list[str] = []

    def add(self, where: str, reason: str, warning: bool = False) -> None:
        """A message skipped for `reason` (or, warning=True, kept with `reason` said of it)."""
        (self.fixed if warning else self.counts)[reason] += 1
        if len(self.examples) < 10:
            self.examples.append(f"{where}: {reason}")

    def warn(self, text: str) -> None:
        if text not in self.warnings:
            self.warnings.append(text)

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def to_dict(self) -> dict:
        warnings = self.warnings + [f"{n} message(s): {r}" for r, n in self.fixed.items()]
        return {"skipped": self.total, "reasons": dict(self.counts), "examples": self.examples, "warnings": warnings}
