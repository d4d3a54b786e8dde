"""Helpers every layer shares: user errors, scalar helpers, atomic files."""
