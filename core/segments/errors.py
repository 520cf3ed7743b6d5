"""Segment pipeline errors."""

from ..errors import Cancelled


class TrainingCancelled(Cancelled):
    """The user cancelled training."""
