"""Imaging-sonar simulator with ground truth (scenes, acoustics, trajectories, scenarios)."""

from .acoustics import AcousticParams, FrameTruth, SonarSimulator, informative_rule
from .runner import Cancelled, simulate
from .scenarios import SCENARIOS, scenario

__all__ = ["AcousticParams", "Cancelled", "FrameTruth", "SCENARIOS", "SonarSimulator", "informative_rule",
           "scenario", "simulate"]
