"""Drives to look at: a trained agent replayed, the expert alone, scripted camera frames."""
