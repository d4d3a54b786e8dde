"""The Gymnasium environments: driving and pendulum, specs, observation modes, ids, catalogue."""
