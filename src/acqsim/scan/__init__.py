"""Scan patterns: exact beam-centre positions along the path and pass finding (when the
beam centre comes within a radius of a direction)."""
