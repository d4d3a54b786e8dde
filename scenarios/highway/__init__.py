"""highway-env as a third track: its scenarios behind the suite's driving-env surface."""
