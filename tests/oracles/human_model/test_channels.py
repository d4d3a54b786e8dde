"""Feedback channels and encodings: the head's lag, the wheel's delay, the paper's bins,
and the simulated human driving a real SUMO road through each channel."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hfbench.drives.expert_drive import drive
from hfbench.oracles.experts.driving_expert import DrivingExpert, make_driving_expert
from hfbench.oracles.human_model.channels import (
    HeadChannel,
    HeadChannelConfig,
    SteerChannel,
    SteerChannelConfig,
)
from hfbench.oracles.human_model.encodings import encode
from hfbench.oracles.human_model.quantizer import Quantizer
from hfbench.protocol.builders import make_expert
from hfbench.protocol.config import RunConfig
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.envs.driving_spec import load_spec


def rise_time_63(channel: HeadChannel, step: float, n: int) -> float:
    """Time [s] for the output to reach 63.2 % of its final value after a gaze step
    from 0 to ``step`` [rad] (linear interpolation between samples)."""
    channel.reset(np.random.default_rng(0))
    channel(0.0)  # the head starts looking straight ahead
    out = np.array([channel(step) for _ in range(n)])
    target = (1.0 - math.exp(-1.0)) * out[-1]
    k = int(np.argmax(out >= target))
    before = out[k - 1] if k > 0 else 0.0
    return channel.dt * (k + (target - before) / (out[k] - before))


@pytest.mark.parametrize("dt", [0.1, 0.01])
@pytest.mark.parametrize("tau", [0.3, 0.6])
def test_head_step_response_has_the_configured_time_constant(dt: float, tau: float) -> None:
    cfg = HeadChannelConfig(time_constant=tau, measurement_noise=0.0)
    channel = HeadChannel(cfg, dt)
    measured = rise_time_63(channel, 0.1, round(10 * tau / dt))
    assert measured == pytest.approx(tau, rel=0.10)
    assert channel(0.1) == pytest.approx(cfg.gain * 0.1, rel=1e-3)  # settles at gain x yaw


def test_head_tracker_filters_the_measurement_noise() -> None:
    cfg = HeadChannelConfig(measurement_noise=0.05, gain=1.0)
    channel = HeadChannel(cfg, 0.1)
    channel.reset(np.random.default_rng(1))
    out = np.array([channel(0.2) for _ in range(3000)])[100:]
    assert out.mean() == pytest.approx(0.2, abs=0.01)
    assert 0.0 < out.std() < 0.05  # the Kalman filter smooths the 0.05 rad reading noise


def test_channels_are_seeded_by_the_generator() -> None:
    def run(seed: int) -> list[float]:
        head, wheel = HeadChannel(), SteerChannel()
        rng = np.random.default_rng(seed)
        head.reset(rng)
        wheel.reset(rng)
        return [head(0.1 * math.sin(k / 5)) + wheel(0.3) for k in range(50)]

    assert run(3) == run(3)
    assert run(3) != run(4)


def test_steer_channel_delays_by_whole_steps_and_adds_motor_noise() -> None:
    wheel = SteerChannel(SteerChannelConfig(delay=0.2, noise_std=0.0), dt=0.1)
    assert wheel.delay_steps == 2
    wheel.reset(np.random.default_rng(0))
    commands = [0.1, 0.2, 0.3, 0.4, 0.5]
    # The first command fills the delay line: the driver was already steering so.
    assert [wheel(c) for c in commands] == pytest.approx([0.1, 0.1, 0.1, 0.2, 0.3])
    noisy = SteerChannel(SteerChannelConfig(delay=0.0, noise_std=0.02), dt=0.1)
    noisy.reset(np.random.default_rng(0))
    out = np.array([noisy(0.5) for _ in range(4000)])
    assert out.mean() == pytest.approx(0.5, abs=0.002)
    assert out.std() == pytest.approx(0.02, rel=0.1)
    assert noisy(5.0) <= 1.0


# ---------------------------------------------------------------------- encodings


def test_discrete_encoding_has_exactly_50_centres_and_keeps_them() -> None:
    q = Quantizer()
    rng = np.random.default_rng(0)
    values = np.linspace(-1.2, 1.2, 20_001)
    for channel in ("steer", "head"):
        out = np.array([encode(v, "discrete", channel, q, rng) for v in values])
        assert np.unique(out).size == 50 and set(np.unique(out)) <= set(q.centres)
        assert [encode(c, "discrete", channel, q, rng) for c in q.centres] == list(q.centres)


def test_continuous_encodings() -> None:
    q = Quantizer()
    rng = np.random.default_rng(0)
    values = rng.uniform(-1.1, 1.1, 20_000)
    assert [encode(v, "continuous", "steer", q, rng) for v in values[:100]] == list(values[:100])
    discrete = np.array([encode(v, "discrete", "head", q, rng) for v in values])
    continuous = np.array([encode(v, "continuous", "head", q, rng) for v in values])
    assert np.all(np.abs(continuous - discrete) <= q.width / 2)
    assert np.all(np.abs(continuous) <= 1.0)
    assert np.unique(continuous).size > 10_000  # no longer on the bin centres
    spread = continuous - discrete  # uniform over one bin: std = w / sqrt(12)
    assert spread.std() == pytest.approx(q.width / math.sqrt(12), rel=0.05)


def test_unknown_names_are_value_errors() -> None:
    q = Quantizer()
    with pytest.raises(ValueError, match="encoding"):
        encode(0.0, "analog", "steer", q, np.random.default_rng(0))
    with pytest.raises(ValueError, match="channel"):
        encode(0.0, "discrete", "joystick", q, np.random.default_rng(0))
    with pytest.raises(ValueError, match="channel"):
        make_driving_expert("joystick", "discrete", "lqr")
    with pytest.raises(ValueError, match="encoding"):
        make_driving_expert("steer", "analog", "lqr")
    with pytest.raises(ValueError, match="oracle"):
        make_driving_expert("steer", "discrete", "mpc")
    with pytest.raises(UserError, match="condition"):
        expert_for_condition("steer-joystick", "lqr", "pure_pursuit", 50)


def expert_for_condition(
    condition: str, steer_oracle: str, head_oracle: str, bins: int
) -> DrivingExpert | None:
    """The expert ``run_setup`` builds for a driving run of that condition."""
    config = RunConfig(
        scenario="curvy_loop",
        condition=condition,
        seed=0,
        steps=1,
        bins=bins,
        steer_oracle=steer_oracle,
        head_oracle=head_oracle,
    )
    return make_expert(config, env=None)  # driving experts read the env only when acting


def test_conditions_map_to_channel_encoding_and_oracle() -> None:
    assert expert_for_condition("sac", "lqr", "pure_pursuit", 50) is None
    expert = expert_for_condition("steer-discrete", "pure_pursuit", "lqr", 20)
    assert (expert.channel, expert.encoding, expert.quantizer.bins) == ("steer", "discrete", 20)
    assert type(expert.steer_oracle).__name__ == "PurePursuit"
    expert = expert_for_condition("head-continuous", "pure_pursuit", "lqr", 50)
    assert (expert.channel, expert.encoding) == ("head", "continuous")
    assert type(expert.steer_oracle).__name__ == "LateralLQR"
    assert expert_for_condition("head-discrete", "lqr", "lqr", 50).channel == "head"
    assert expert_for_condition("steer-continuous", "lqr", "lqr", 50).encoding == "continuous"


# ---------------------------------------------------------------------- on the road


def lap_of_curvy_loop(expert: DrivingExpert, seed: int = 0) -> tuple[int, int, float]:
    """(laps, off-road events, mean |lateral| [m]) of one lap of curvy_loop."""
    log = drive(load_spec("curvy_loop"), expert, 1, seed)
    assert log.collisions == 0
    return log.laps_completed, log.off_road_events, float(np.mean(log.lateral))


def test_expert_actions_are_float32_and_in_range() -> None:
    from hfbench.scenarios.envs.driving_env import DrivingEnv

    env = DrivingEnv(load_spec("curvy_loop"))
    env.reset(seed=0)
    for name in ("steer-continuous", "head-continuous", "head-discrete"):
        expert = expert_for_condition(name, "lqr", "pure_pursuit", 50)
        expert.reset(np.random.default_rng(0))
        action = expert.act(env)
        assert action.dtype == np.float32 and action.shape == (2,)
        assert env.action_space.contains(action)


@pytest.mark.parametrize("encoding", ["continuous", "discrete"])
def test_head_channel_alone_drives_a_lap_but_worse_than_the_wheel(
    encoding: str, record_property
) -> None:
    head = lap_of_curvy_loop(make_driving_expert("head", encoding, "pure_pursuit"))
    wheel = lap_of_curvy_loop(make_driving_expert("steer", encoding, "pure_pursuit"))
    record_property("head_mean_abs_lateral", head[2])
    record_property("steer_mean_abs_lateral", wheel[2])
    print(f"curvy_loop {encoding}: head {head[2]:.3f} m, steer {wheel[2]:.3f} m")
    assert head[:2] == (1, 0) and wheel[:2] == (1, 0)
    assert head[2] > 1.5 * wheel[2]  # imperfect, yet on the road for the whole lap


def test_combined_condition_is_opt_in_and_builds_both_channels() -> None:
    from hfbench.oracles.experts.driving_expert import CombinedDrivingExpert
    from hfbench.protocol.conditions import HEAD_STEER_DISCRETE, conditions_of

    assert HEAD_STEER_DISCRETE not in conditions_of("driving")
    assert HEAD_STEER_DISCRETE in conditions_of("driving", every=True)
    expert = expert_for_condition(HEAD_STEER_DISCRETE.name, "lqr", "pure_pursuit", 20)
    assert isinstance(expert, CombinedDrivingExpert)
    assert (expert.steer_expert.channel, expert.head_expert.channel) == ("steer", "head")
    assert expert.steer_expert.encoding == expert.head_expert.encoding == "discrete"
    assert expert.quantizer.bins == 20


def test_combined_expert_gives_the_binned_mean_of_both_channels() -> None:
    from hfbench.protocol.conditions import HEAD_STEER_DISCRETE
    from hfbench.scenarios.envs.driving_env import DrivingEnv

    env = DrivingEnv(load_spec("curvy_loop"))
    env.reset(seed=0)
    expert = expert_for_condition(HEAD_STEER_DISCRETE.name, "lqr", "pure_pursuit", 50)
    expert.reset(np.random.default_rng(0))
    centres = expert.quantizer.centres
    for _ in range(40):
        action = expert.act(env)
        steer = expert.steer_expert.last_command.encoded[0]
        head = expert.head_expert.last_command.encoded[0]
        assert action.dtype == np.float32 and env.action_space.contains(action)
        assert np.min(np.abs(centres - action[0])) < 1e-6  # one of the 50 commands
        assert abs(action[0] - 0.5 * (steer + head)) <= 0.5 * expert.quantizer.width + 1e-6
        env.step(action)


def test_combined_expert_drives_a_lap_of_curvy_loop() -> None:
    from hfbench.protocol.conditions import HEAD_STEER_DISCRETE

    expert = expert_for_condition(HEAD_STEER_DISCRETE.name, "lqr", "pure_pursuit", 50)
    assert lap_of_curvy_loop(expert)[:2] == (1, 0)


# ---------------------------------------------------------------------- a person's imperfections


def test_the_human_model_stages_are_off_by_default() -> None:
    """Defaults reproduce the published wheel and head exactly (no extra draw, no change)."""
    commands = np.sin(np.linspace(0.0, 8.0, 60))
    for make, explicit in (
        (SteerChannel, SteerChannelConfig(lag=0.0, hold=0.0, lead=0.0, noise_gain=0.0)),
        (HeadChannel, HeadChannelConfig(delay=0.0, noise_gain=0.0, drift_std=0.0)),
    ):
        plain, off = make(), make(explicit)
        plain.reset(np.random.default_rng(5))
        off.reset(np.random.default_rng(5))
        assert [plain(c) for c in commands] == [off(c) for c in commands]


def test_neuromuscular_lag_is_a_first_order_step_response() -> None:
    wheel = SteerChannel(SteerChannelConfig(delay=0.0, noise_std=0.0, lag=0.1), dt=0.01)
    wheel.reset(np.random.default_rng(0))
    wheel(0.0)
    out = [wheel(0.5) for _ in range(10)]  # 0.1 s = one time constant
    assert out[-1] == pytest.approx(0.5 * (1.0 - math.exp(-1.0)), rel=1e-9)


def test_intermittent_corrections_hold_the_wheel_between_them() -> None:
    wheel = SteerChannel(SteerChannelConfig(delay=0.0, noise_std=0.0, hold=0.3), dt=0.1)
    assert wheel.hold_steps == 3
    wheel.reset(np.random.default_rng(0))
    out = [wheel(0.01 * k) for k in range(10)]
    assert out == pytest.approx([0.0, 0.0, 0.0, 0.03, 0.03, 0.03, 0.06, 0.06, 0.06, 0.09])


def test_lead_adds_the_commands_rate() -> None:
    wheel = SteerChannel(SteerChannelConfig(delay=0.0, noise_std=0.0, lead=0.2), dt=0.1)
    wheel.reset(np.random.default_rng(0))
    out = [wheel(0.01 * k) for k in range(5)]
    assert out[0] == 0.0
    assert out[1:] == pytest.approx([0.01 * k + 0.2 * 0.01 / 0.1 for k in range(1, 5)])


def test_motor_noise_grows_with_the_command() -> None:
    config = SteerChannelConfig(delay=0.0, noise_std=0.01, noise_gain=0.2)
    stds = []
    for command in (0.0, 0.5):
        wheel = SteerChannel(config)
        wheel.reset(np.random.default_rng(1))
        stds.append(np.std([wheel(command) for _ in range(4000)]))
    assert stds[0] == pytest.approx(0.01, rel=0.1)
    assert stds[1] == pytest.approx(math.hypot(0.01, 0.1), rel=0.1)


@pytest.mark.parametrize("channel", ["steer", "head"])
def test_drift_is_slow_with_its_stationary_std(channel: str) -> None:
    """Across episodes the drift has its std; within one it barely moves in a step."""
    if channel == "steer":
        make = lambda: SteerChannel(  # noqa: E731
            SteerChannelConfig(delay=0.0, noise_std=0.0, drift_std=0.05, drift_time=5.0)
        )
        scale = 1.0
    else:
        make = lambda: HeadChannel(  # noqa: E731
            HeadChannelConfig(measurement_noise=0.0, drift_std=0.05, drift_time=5.0)
        )
        scale = HeadChannelConfig().gain
    firsts, steps = [], []
    for episode in range(400):
        signal = make()
        signal.reset(np.random.default_rng(episode))
        out = np.array([signal(0.0) for _ in range(30)])
        firsts.append(out[-1])
        steps.append(np.abs(np.diff(out)).mean())
    assert np.std(firsts) == pytest.approx(0.05 * scale, rel=0.15)
    assert np.mean(steps) < 0.2 * 0.05 * scale


def test_head_delay_shifts_its_response_by_whole_steps() -> None:
    quiet = {"measurement_noise": 0.0}
    late = HeadChannel(HeadChannelConfig(delay=0.3, **quiet), dt=0.1)
    now = HeadChannel(HeadChannelConfig(**quiet), dt=0.1)
    gaze = [0.0] * 3 + [0.2] * 20
    for head in (late, now):
        head.reset(np.random.default_rng(0))
    a, b = [late(g) for g in gaze], [now(g) for g in gaze]
    assert a[:6] == pytest.approx([0.0] * 6) and a[3:] != b[3:]
    assert a[6:] == pytest.approx(b[3:-3])


def test_gaze_time_moves_the_point_the_head_expert_looks_at() -> None:
    from hfbench.oracles.controllers.pure_pursuit import DEFAULT_GAIN
    from hfbench.oracles.human_model.channels import GAZE_TIME

    assert GAZE_TIME == DEFAULT_GAIN  # the default gaze is pure pursuit's look-ahead
    near = make_driving_expert("head", "continuous", "lqr")
    far = make_driving_expert(
        "head", "continuous", "lqr", head_config=HeadChannelConfig(gaze_time=0.6)
    )
    assert near.gaze.config.gain == DEFAULT_GAIN and far.gaze.config.gain == 0.6
    same = make_driving_expert("head", "continuous", "pure_pursuit")
    assert same.gaze is same.steer_oracle
