"""Sonar data model: frames, sonar descriptions, mounting, geometry and navigation."""

from .frame import Mounting, PolarFrame, SonarSpec
from .geometry import FanGeometry, polar_to_sonar, sonar_to_polar, sonar_to_world
from .nav import NavTrack, Pose

__all__ = [
    "FanGeometry", "Mounting", "NavTrack", "PolarFrame", "Pose", "SonarSpec",
    "polar_to_sonar", "sonar_to_polar", "sonar_to_world",
]
