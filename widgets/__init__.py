"""Qt views and panels; each takes the Session and subscribes to its events."""
