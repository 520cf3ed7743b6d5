"""Segment pipeline errors."""


class TrainingCancelled(Exception):
    """The user cancelled training."""
