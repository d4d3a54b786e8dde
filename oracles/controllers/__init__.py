"""Controllers that read the true state: pure pursuit, lateral LQR, pendulum LQR, speed keeping."""
