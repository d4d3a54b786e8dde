"""Sweeps: the runs still to do as work units, their backends, progress and resume."""
