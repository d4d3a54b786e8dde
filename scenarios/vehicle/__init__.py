"""Vehicle dynamics of the ego car."""
