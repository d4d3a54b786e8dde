"""``hfbench run``: train every (condition, seed) of a scenario and write the leaderboard."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hfbench.analysis import leaderboard
from hfbench.cli.arguments import (
    add_road_arguments,
    car_options,
    non_negative_int,
    positive_int,
)
from hfbench.oracles.experts.driving_expert import ORACLES
from hfbench.protocol.builders import conditions_for, validate
from hfbench.protocol.conditions import BASELINE
from hfbench.protocol.config import TRAINERS, RunConfig, SACConfig, default_of
from hfbench.protocol.hyperparams import load_hyperparams
from hfbench.protocol.presets import DEFAULT_PRESET, load_preset, preset_names
from hfbench.records.run_files import ensure_writable, write_json_atomic
from hfbench.records.run_record import load_records
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.envs.highway_tracks import highway_track, is_highway
from hfbench.scenarios.envs.registry import get_scenario
from hfbench.scenarios.sumo.lane_route import DEFAULT_VCLASS
from hfbench.scenarios.sumo.network import network_digest
from hfbench.scenarios.vehicle.cars import VEHICLES
from hfbench.sweep.orchestrator import run_sweep
from hfbench.sweep.progress import make_reporter
from hfbench.sweep.work_units import EXIT_FAILED, SweepOptions, os_error_reason

DEFAULT_OUT_ROOT = Path("results/runs")
PENDULUM_EPISODE_STEPS = 1000  # InvertedPendulum-v5's time limit [steps]
# Bounds checked before anything is allocated: the batched trainer keeps every executed
# action of a run (steps x action dim x 4 bytes), so 10^12 steps would ask for terabytes,
# and 10^11 seeds would build configs without end.
MAX_RUN_STEPS = 100_000_000  # [env steps] per run; the paper's runs take up to 2e6
MAX_SWEEP_RUNS = 100_000  # runs (conditions x seeds) of one sweep
LEADERBOARD_FILE = leaderboard.LEADERBOARD_FILE
MEMORY_TRAIN_STEPS = 150  # --measure-memory trains this far: past the 100-step warm-up
HUMAN_FLAGS = (
    "human",
    "human_profile",
    "realtime_factor",
    "channel_profile",
    "joystick",
    "participant",
    "session_notes",
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``run``."""
    p = sub.add_parser("run", help="train SAC with and without feedback, write the leaderboard")
    add_road_arguments(p, "scenario name (hfbench list)")
    p.add_argument("--conditions", help="comma-separated conditions (default: all that apply)")
    p.add_argument(
        "--hyperparams",
        type=Path,
        metavar="FILE",
        help="SAC hyper-parameters (TOML or YAML of SACConfig fields, RL Zoo style), recorded "
        "in every run's config",
    )
    p.add_argument("--seeds", type=positive_int, help="seeds per condition (0..N-1)")
    budget = p.add_mutually_exclusive_group()
    budget.add_argument("--steps", type=positive_int, help="training budget per run [env steps]")
    budget.add_argument(
        "--episodes", type=positive_int, help="training budget per run [training episodes]"
    )
    p.add_argument("--preset", choices=preset_names(), default=DEFAULT_PRESET)
    p.add_argument("--feedback-steps", type=non_negative_int, help="feedback window [steps]")
    p.add_argument("--period", type=positive_int, help="expert acts every K-th step")
    p.add_argument(
        "--expert-acts",
        type=positive_int,
        default=default_of("expert_acts"),
        help="steps of every --period the expert takes (1; e.g. --period 3 --expert-acts 2)",
    )
    p.add_argument("--bins", type=positive_int, help="bins of the discrete encoding")
    p.add_argument(
        "--obs",
        help="observation: latent (the default on SUMO roads), truth, truth_scaled (the truth "
        "features over their typical magnitudes) or camera; highway-env: kinematics, truth, "
        "truth_scaled, latent; each scenario's in hfbench list",
    )
    p.add_argument(
        "--encoder",
        help="autoencoder of the latent observation: plain (the paper's), readout, or a .pt path",
    )
    p.add_argument("--eval-episodes", type=non_negative_int, help="evaluation episodes")
    p.add_argument(
        "--vehicle",
        choices=VEHICLES,
        help="driving: the ego car, dynamic (tyres that saturate; default) or kinematic "
        "(the first published results' bicycle, no grip limit); not on highway-env's "
        "scenarios (their own car)",
    )
    p.add_argument(
        "--friction",
        type=float,
        help="driving, dynamic car: road friction mu (1.0 dry asphalt, the default; 0.6 wet)",
    )
    p.add_argument("--steer-oracle", choices=ORACLES, default=default_of("steer_oracle"))
    p.add_argument("--head-oracle", choices=ORACLES, default=default_of("head_oracle"))
    p.add_argument("--workers", type=positive_int, help="worker processes (default: CPUs)")
    p.add_argument("--backend", choices=("local", "ray"), default="local")
    p.add_argument("--address", help="Ray cluster address for --backend ray (default: local Ray)")
    p.add_argument("--out", type=Path, help="sweep folder (default: results/runs/SCENARIO)")
    p.add_argument("--tensorboard", type=Path, help="write TensorBoard logs of every run there")
    p.add_argument(
        "--record-transitions",
        action="store_true",
        help="keep every step (observation, action, reward, who acted) in DIR/transitions/ "
        "for hfbench export",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.add_argument(
        "--trainer",
        choices=TRAINERS,
        help="batched: all runs of a sweep in one batched SAC (default; sb3 with --human); "
        "sb3: one SB3 SAC each",
    )
    p.add_argument("--precision", choices=("auto", "fp32", "bf16"), default="auto")
    p.add_argument("--device", choices=("auto", "cpu", "cuda"), default="auto")
    p.add_argument(
        "--checkpoint-every",
        type=positive_int,
        metavar="STEPS",
        help="batched: checkpoint every STEPS env steps per run (default: every 5 minutes)",
    )
    p.add_argument(
        "--measure-memory",
        type=Path,
        metavar="FILE",
        help="train nothing: build the sweep as one batch at its full budget, measure its peak "
        "memory (buffers filled, a checkpoint saved and resumed) and write it to FILE (JSON)",
    )
    p.add_argument(
        "--no-save-policy",
        action="store_true",
        help="do not save the runs' final policies to DIR/policies/ (saved by default)",
    )
    p.add_argument(
        "--human",
        help="a person gives the feedback, in real time: keyboard, gamepad, wheel (steer-*), "
        "opentrack[:PORT] (head-*), or simulated (the simulated human as a device)",
    )
    p.add_argument("--human-profile", help="device profile of --human: shipped name or TOML")
    p.add_argument(
        "--realtime-factor", type=float, help="--human: speed-up over real time (default 1)"
    )
    p.add_argument(
        "--joystick",
        metavar="N|NAME",
        help="--human gamepad/wheel: which joystick, by index or part of its name "
        "(hfbench human devices lists them; default: the first)",
    )
    p.add_argument("--participant", metavar="ID", help="--human: the person's id, recorded")
    p.add_argument("--session-notes", metavar="TEXT", help="--human: notes kept in the recording")
    p.add_argument(
        "--channel-profile",
        type=Path,
        metavar="LEVEL|FILE",
        help="the simulated human: a shipped level (expert, typical, novice; hfbench list) "
        "or a person's twin (TOML of hfbench human calibrate); recorded in the run config",
    )
    p.set_defaults(handler=main)


def scenario_name_and_kind(args: argparse.Namespace) -> tuple[str, str, tuple[str, ...]]:
    """Scenario name, kind and observation modes, for a catalogue scenario or ``--net``.

    Raises:
        UserError: Unknown scenario, or a ``--net`` that is missing or unusable.
    """
    if args.net is None:
        if args.route or args.vclass != DEFAULT_VCLASS:
            raise UserError("--route and --vclass apply to --net only")
        scenario = get_scenario(args.scenario)
        return scenario.name, scenario.kind, scenario.observations
    if not args.net.is_file():
        raise UserError(f"no such network file: {args.net}")
    from hfbench.protocol.builders import check_user_network

    observations = check_user_network(args.net, _route(args), args.vclass)
    return f"net:{args.net.name.removesuffix('.net.xml')}", "driving", observations


def episode_step_limit(
    name: str,
    kind: str,
    net: Path | None,
    route: tuple[str, ...],
    vclass: str = DEFAULT_VCLASS,
) -> int:
    """The episode step limit of a scenario [steps] (the cap of an episode budget)."""
    if kind == "pendulum":
        return PENDULUM_EPISODE_STEPS
    if is_highway(name):
        return highway_track(name).max_steps
    from hfbench.scenarios.envs.driving_spec import load_spec, spec_from_net

    spec = load_spec(name) if net is None else spec_from_net(net, list(route) or None, vclass)
    return spec.max_steps


def _route(args: argparse.Namespace) -> tuple[str, ...]:
    return tuple(e for e in (args.route or "").split(",") if e)


def parse_conditions(text: str) -> list[str]:
    """The ``--conditions`` list, in the order given.

    Raises:
        UserError: Empty, or a condition named twice (it would train the same runs twice).
    """
    conditions = [c.strip() for c in text.split(",")]
    if not any(conditions):
        raise UserError("--conditions is empty; name at least one (hfbench list shows them)")
    if "" in conditions:
        raise UserError(f"--conditions {text!r} has an empty name")
    twice = sorted({c for c in conditions if conditions.count(c) > 1})
    if twice:
        raise UserError(f"--conditions names {', '.join(twice)} more than once")
    return conditions


def build_configs(args: argparse.Namespace) -> list[RunConfig]:
    """Every run of the sweep the arguments describe, validated.

    Raises:
        UserError: Anything the user chose that cannot run.
    """
    name, kind, observations = scenario_name_and_kind(args)
    vehicle, friction = car_options(name, args.vehicle, args.friction)
    preset = load_preset(args.preset, kind)
    obs = args.obs or observations[0]
    if args.encoder is not None and obs != "latent":
        raise UserError(f"--encoder applies to the latent observation, not {obs!r}")
    encoder = ("", "")
    if obs == "latent":
        from hfbench.encoders.autoencoder import default_weights, encoder_identity

        encoder = encoder_identity(args.encoder or default_weights(name))
    episodes = args.episodes or (None if args.steps else preset.episodes)
    steps = args.steps or preset.steps
    if episodes is not None:
        steps = episodes * episode_step_limit(name, kind, args.net, _route(args), args.vclass)
    if steps > MAX_RUN_STEPS:
        raise UserError(
            f"a run of {steps:,} steps is more than hfbench trains ({MAX_RUN_STEPS:,}; the "
            "paper's runs take up to 2 million): lower --steps or --episodes"
        )
    seeds = args.seeds or preset.seeds
    trainer, precision = _trainer_and_precision(args)
    base = RunConfig(
        scenario=name,
        condition=BASELINE.name,
        seed=0,
        steps=steps,
        episodes=episodes,
        encoder=encoder[0],
        encoder_sha256=encoder[1],
        feedback_steps=(
            preset.feedback_steps if args.feedback_steps is None else args.feedback_steps
        ),
        period=args.period or preset.period,
        expert_acts=args.expert_acts,
        bins=args.bins or preset.bins,
        obs=obs,
        eval_episodes=preset.eval_episodes if args.eval_episodes is None else args.eval_episodes,
        steer_oracle=args.steer_oracle,
        head_oracle=args.head_oracle,
        vehicle=vehicle,
        friction=friction,
        net=str(args.net.resolve()) if args.net is not None else None,
        route=_route(args),
        vclass=args.vclass if args.net is not None else DEFAULT_VCLASS,
        net_sha256=network_digest(args.net) if args.net is not None else None,
        trainer=trainer,
        precision=precision,
        sac=load_hyperparams(args.hyperparams) if args.hyperparams else SACConfig(),
    )
    if args.conditions is not None:
        conditions = parse_conditions(args.conditions)
    else:
        conditions = [c.name for c in conditions_for(base)]
    if args.obs is not None and args.obs not in observations:
        raise UserError(
            f"observation {args.obs!r} not offered (choose from: {', '.join(observations)})"
        )
    if seeds * len(conditions) > MAX_SWEEP_RUNS:
        raise UserError(
            f"{seeds:,} seeds x {len(conditions)} conditions is more runs than a sweep takes "
            f"({MAX_SWEEP_RUNS:,}): lower --seeds"
        )
    configs = []
    for condition in conditions:
        for seed in range(seeds):
            config = RunConfig(**{**base.__dict__, "condition": condition, "seed": seed})
            validate(config)
            configs.append(config)
    if any(getattr(args, k, None) is not None for k in HUMAN_FLAGS):
        from hfbench.sweep.human_runs import human_configs

        configs = human_configs(configs, args)
    return configs


def _trainer_and_precision(args: argparse.Namespace) -> tuple[str, str]:
    """The run's trainer (``RunConfig``'s default unless ``--trainer``) and precision."""
    trainer = getattr(args, "trainer", None) or default_of("trainer")
    if trainer == "sb3" or getattr(args, "human", None) is not None:
        return "sb3", "fp32"  # human sessions run FeedbackSAC
    from hfbench.training.batched.sac import resolve_device, resolve_precision

    try:
        return trainer, resolve_precision(args.precision, resolve_device(args.device))
    except ValueError as error:
        raise UserError(str(error)) from None


def sweep_options(args: argparse.Namespace, trainer: str) -> SweepOptions:
    """The sweep's options from the command line (each trainer reads the fields it has)."""
    device = "cpu"
    if trainer == "batched":
        from hfbench.training.batched.sac import resolve_device

        device = resolve_device(args.device).type
    return SweepOptions(
        workers=args.workers,
        backend=args.backend,
        address=args.address,
        tensorboard_dir=args.tensorboard,
        save_policy=not args.no_save_policy,
        record_transitions=args.record_transitions,
        device=device,
        checkpoint_every=args.checkpoint_every,
    )


def _require_tensorboard() -> None:
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        raise UserError(
            "--tensorboard needs TensorBoard: pip install 'hfbench[tensorboard]'"
        ) from None


def _measure_memory(args: argparse.Namespace, configs: list[RunConfig]) -> int:
    from hfbench.records.provenance import git_commit, machine
    from hfbench.sweep.batch_memory import LIMIT_MIB, measure

    if configs[0].trainer != "batched":
        raise UserError("--measure-memory measures the batched trainer's batch (--trainer batched)")
    path: Path = args.measure_memory
    ensure_writable(path.parent if str(path.parent) else Path("."))
    document = measure(configs, train_steps=MEMORY_TRAIN_STEPS)
    document["machine"] = machine()
    document["git_commit"] = git_commit()
    write_json_atomic(path, document)
    verdict = "under" if document["under_limit"] else "over"
    print(
        f"peak {document['peak_rss_mib']:.0f} MiB for {document['runs']} runs as one batch: "
        f"{verdict} {LIMIT_MIB} MiB; figures: {path}"
    )
    return 0


def _warn_if_the_window_covers_the_run(config: RunConfig) -> None:
    """One line on stderr where a step budget leaves no step after the feedback window."""
    if config.episodes is None and config.steps <= config.feedback_steps:
        print(
            f"hfbench: warning: the feedback window ({config.feedback_steps} steps) covers the "
            f"whole run ({config.steps} steps): no step is the agent's alone "
            "(--feedback-steps sets the window)",
            file=sys.stderr,
        )


def main(args: argparse.Namespace) -> int:
    """Run the sweep, then write and print the leaderboard."""
    configs = build_configs(args)
    if args.measure_memory is not None:
        return _measure_memory(args, configs)
    out = args.out or DEFAULT_OUT_ROOT / configs[0].scenario.replace(":", "-")
    ensure_writable(out)
    if args.tensorboard is not None:
        _require_tensorboard()
        ensure_writable(args.tensorboard)
    if args.record_transitions and args.backend != "local":
        raise UserError("--record-transitions needs --backend local")
    if args.record_transitions and configs[0].trainer == "batched":
        raise UserError("--record-transitions needs --trainer sb3 (the batched trainer keeps none)")
    if args.human is not None:  # sessions here, one by one; run_sweep then finds them done
        from hfbench.sweep.human_runs import run_from_args

        run_from_args(args, configs, out)
    reporter = make_reporter(args.quiet)
    if configs[0].trainer == "batched":
        from hfbench.sweep.batched_units import check_batchable

        check_batchable(configs)
    if not args.quiet:  # once every check has passed: a refused command prints its error alone
        _warn_if_the_window_covers_the_run(configs[0])
    # SweepInterrupted goes to the CLI: one line, exit 130/143/1.
    result = run_sweep(configs, out, sweep_options(args, configs[0].trainer), reporter)
    runs = load_records([out], skip_invalid=True, warn=sys.stderr)
    if runs:
        document = leaderboard.build(runs)
        try:
            write_json_atomic(out / LEADERBOARD_FILE, document)
        except OSError as error:  # the disk filled up during the sweep, say
            print(f"hfbench: error: {os_error_reason(error)}", file=sys.stderr)
            return EXIT_FAILED
        if not args.quiet:
            leaderboard.print_table(document)
            print(f"leaderboard: {out / LEADERBOARD_FILE}")
    if result.failed:
        print(
            f"hfbench: error: {len(result.failed)} of {len(configs)} runs failed (named "
            "above); run the same command again to retry them",
            file=sys.stderr,
        )
        return EXIT_FAILED
    return 0
