from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv
from hfbench.studies.env_stepping import expert_driven_steps_per_second
from hfbench.studies.perf import driving_env_rate


def test_the_expert_drives_the_env_and_only_env_time_counts():
    env = DrivingEnv("curvy_loop", DrivingConfig(obs="truth"))
    try:
        rate = expert_driven_steps_per_second(env, 0.05)
        assert rate > 100  # tens of microseconds a step; the expert's time is not counted
        env.step(env.action_space.sample())  # the caller still owns an open env
    finally:
        env.close()


def test_perf_measures_sumo_and_highway_env_through_the_same_loop():
    assert driving_env_rate("curvy_loop", "truth", 0.05, vehicle="kinematic") > 100
    assert driving_env_rate("highway:lane-keeping", "kinematics", 0.05) > 10
