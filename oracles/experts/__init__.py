"""Experts as the trainer sees them: an oracle through a channel and an encoding."""
