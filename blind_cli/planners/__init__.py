"""Trajectory planners (``blind.planners`` plugins)."""
