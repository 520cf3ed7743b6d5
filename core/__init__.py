"""SonarDesk core: the whole product without a screen (no Qt, no widgets, no app)."""

__version__ = "0.1.0"
