"""Protocol labels name the settings that differ among a scenario's protocols."""

from hfbench.analysis.protocol_labels import protocol_tags

LATENT_KINEMATIC = {"obs": "latent", "vehicle": "kinematic", "friction": 1.0, "episodes": 90}
LATENT_DYNAMIC = {**LATENT_KINEMATIC, "vehicle": "dynamic"}
TRUTH_KINEMATIC = {**LATENT_KINEMATIC, "obs": "truth"}


def test_one_protocol_needs_no_tag() -> None:
    assert protocol_tags({("hairpin", "a" * 16): LATENT_KINEMATIC}) == {("hairpin", "a" * 16): ""}


def test_the_published_observation_tags_stay() -> None:
    tags = protocol_tags(
        {("curvy_loop", "a" * 16): LATENT_KINEMATIC, ("curvy_loop", "b" * 16): TRUTH_KINEMATIC}
    )
    assert tags == {("curvy_loop", "a" * 16): "latent", ("curvy_loop", "b" * 16): "truth"}


def test_only_the_differing_settings_are_named() -> None:
    tags = protocol_tags(
        {
            ("curvy_loop", "a" * 16): LATENT_KINEMATIC,
            ("curvy_loop", "b" * 16): LATENT_DYNAMIC,
            ("curvy_loop", "c" * 16): TRUTH_KINEMATIC,
            ("pendulum", "d" * 16): {"obs": "truth"},
        }
    )
    assert tags[("curvy_loop", "a" * 16)] == "latent, kinematic"
    assert tags[("curvy_loop", "b" * 16)] == "latent, dynamic"
    assert tags[("curvy_loop", "c" * 16)] == "truth, kinematic"
    assert tags[("pendulum", "d" * 16)] == ""


def test_levels_split_by_channel_then_by_id() -> None:
    expert = {**LATENT_DYNAMIC, "human_level": "expert", "channels": ("head", "steer")}
    steer = {**LATENT_DYNAMIC, "human_level": "typical", "channels": ("steer",)}
    head = {**LATENT_DYNAMIC, "human_level": "typical", "channels": ("head",)}
    tags = protocol_tags({("c", "a" * 16): expert, ("c", "b" * 16): steer, ("c", "e" * 16): head})
    assert tags == {
        ("c", "a" * 16): "expert",
        ("c", "b" * 16): "typical, steer",
        ("c", "e" * 16): "typical, head",
    }
    twins = protocol_tags({("c", "a" * 16): steer, ("c", "b" * 16): steer})
    assert twins == {("c", "a" * 16): "steer (aaaaaaaa)", ("c", "b" * 16): "steer (bbbbbbbb)"}


def test_friction_and_budget_are_readable() -> None:
    wet = {**LATENT_DYNAMIC, "friction": 0.6, "episodes": 45}
    tags = protocol_tags({("c", "a" * 16): LATENT_DYNAMIC, ("c", "b" * 16): wet})
    assert tags == {("c", "a" * 16): "μ 1, 90 episodes", ("c", "b" * 16): "μ 0.6, 45 episodes"}


def test_the_precision_tells_two_sweeps_of_one_protocol_apart() -> None:
    bf16 = {"obs": "truth", "precision": "bf16", "human_level": "expert"}
    fp32 = {**bf16, "precision": "fp32"}
    typical = {**fp32, "human_level": "typical"}
    p = "pendulum"
    tags = protocol_tags({(p, "a" * 16): bf16, (p, "b" * 16): fp32, (p, "c" * 16): typical})
    assert tags == {
        ("pendulum", "a" * 16): "bf16, expert",
        ("pendulum", "b" * 16): "fp32, expert",
        ("pendulum", "c" * 16): "fp32, typical",
    }
