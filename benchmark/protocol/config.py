"""The complete configuration of one training run; written into its result file."""

from __future__ import annotations

import hashlib
import json
from dataclasses import MISSING, asdict, dataclass, field, fields, replace
from enum import Enum
from typing import Any

from hfbench.scenarios.envs.highway_tracks import HIGHWAY_TRACKS

CONFIG_VERSION = 1
PENDULUM_SCENARIO = "pendulum"  # the registry's name of the MuJoCo track
# The trainers, the default first: the suite's batched SAC, or one SB3 SAC per run.
TRAINERS = ("batched", "sb3")


class BudgetUnit(Enum):
    """What a run's budget counts: env steps, or training episodes (``--episodes``)."""

    STEPS = "steps"
    EPISODES = "episodes"


# Fields added after version 1 and their defaults (left out of ``to_dict`` at the default).
LATER_FIELDS: dict[str, Any] = {
    "channel_params": (),
    "human": None,
    "trainer": "sb3",
    "precision": "fp32",
    "vehicle": "kinematic",
    "friction": 1.0,
    "highway_env": "",
}


@dataclass(frozen=True)
class SACConfig:
    """Stable-Baselines3 SAC hyper-parameters (SB3 defaults unless stated).

    Attributes:
        learning_rate: Adam step size, > 0.
        buffer_size: Replay capacity [transitions], >= 1; capped at ``steps`` by the trainer.
        learning_starts: Steps of uniform random actions before the first update, >= 0.
        batch_size: Transitions per gradient step, >= 1.
        gamma: Discount factor in (0, 1).
        tau: Target-network Polyak coefficient in (0, 1].
        net_arch: Hidden layer sizes of actor and critics.
        torch_threads: CPU threads for torch in the run's process, >= 1 (1 keeps runs
            reproducible and lets one worker per core run side by side).
    """

    learning_rate: float = 3e-4
    buffer_size: int = 1_000_000
    learning_starts: int = 100
    batch_size: int = 256
    gamma: float = 0.99
    tau: float = 0.005
    net_arch: tuple[int, ...] = (256, 256)
    torch_threads: int = 1


@dataclass(frozen=True)
class RunConfig:
    """One (scenario, condition, seed) training run.

    Attributes:
        scenario: Scenario name (``hfbench list``), or ``"net:<file stem>"`` for a user network.
        condition: Feedback condition, e.g. ``"sac"``, ``"oracle-discrete"``, ``"steer-discrete"``.
        seed: Seeds env, oracle noise, SAC and torch, >= 0.
        steps: Training budget [env steps], >= 1; with ``episodes`` set, the cap on env
            steps (``episodes`` x the episode step limit, never reached).
        feedback_steps: The expert acts only on steps t < feedback_steps [env steps], >= 0
            (paper: 5000).
        period: Within the window the expert acts on steps with t % period < expert_acts,
            >= 1 (paper: 2, i.e. alternate steps).
        expert_acts: Steps of every ``period`` the expert takes, 1 <= expert_acts <= period
            (paper: 1); e.g. period 3 and expert_acts 2 give the expert 2 of 3 steps.
        bins: Number of equal bins of the discrete encoding over the action range, >= 1
            (paper: 50).
        obs: Observation mode: ``"truth"``, ``"camera"`` or ``"latent"``.
        eval_episodes: Episodes of the deterministic policy evaluated after training, >= 0.
        steer_oracle: Oracle behind the steer channel (driving): ``"lqr"`` or ``"pure_pursuit"``.
        head_oracle: Oracle behind the head channel (driving).
        net: Path of a user ``.net.xml`` (driving on any network), or None.
        route: Edge ids of the route on ``net``; empty = picked automatically.
        vclass: SUMO vehicle class whose lanes the car may use on ``net``.
        net_sha256: SHA-256 of the ``net`` file's content (hex), so that an edited network
            gets new run ids; ``None`` for catalogue scenarios.
        episodes: Training budget [episodes], >= 1, or None for a step budget: training
            ends when that many training episodes have ended (paper: 90 for driving).
        encoder: Autoencoder weights of the ``latent`` observation (a name in the
            package's weights folder, e.g. ``"plain"`` or ``"readout"``, or a ``.pt`` path);
            ``""`` where the observation uses no encoder.
        encoder_sha256: SHA-256 (hex) of the encoder's weights file, ``""`` with no
            encoder: runs with different weights never share an id.
        channel_params: (name, value) constants of the condition's channel (a person's
            simulated twin or a shipped level, ``--channel-profile``):
            ``SteerChannelConfig`` or ``HeadChannelConfig`` fields, ``PendulumHandConfig``
            fields on the pendulum; empty = the default simulated human (the ideal LQR
            on the pendulum).
        human: The device through which a person gives the feedback (``--human``: e.g.
            ``"wheel"``, ``"opentrack"``), or None for the simulated human.
        sac: SAC hyper-parameters.
        trainer: ``"batched"`` (the default: ``hfbench.training.batched.sac``, the runs of a
            sweep trained together) or ``"sb3"`` (one SB3 SAC per process). Part of the
            protocol: trainers never mix.
        precision: Matrix-product precision of the trainer: ``"fp32"`` or ``"bf16"``
            (batched only; sb3 is always fp32).
        vehicle: The ego car's model (driving): ``"dynamic"`` (single track with tyres
            that saturate, ``hfbench.scenarios.vehicle.single_track``) or ``"kinematic"``
            (the kinematic bicycle of the first published results; no grip limit). On
            highway-env's scenarios its own car, set here: ``"highway-kinematic"``
            (racetrack: its kinematic ``Vehicle``) or ``"highway-bicycle"`` (lane keeping:
            its ``BicycleVehicle``, linear tyres).
        friction: Road friction coefficient μ [-] of the dynamic car, in (0, 1.5]
            (1.0 dry asphalt, about 0.6 wet); the kinematic car ignores it.
        highway_env: On a highway-env scenario (``"highway:..."``), its highway-env
            release, env id, config and observation arguments in one line
            (``HighwayTrack.describe``), set here; ``""`` elsewhere.
    """

    scenario: str
    condition: str
    seed: int
    steps: int
    feedback_steps: int = 5000
    period: int = 2
    expert_acts: int = 1
    bins: int = 50
    obs: str = "truth"
    eval_episodes: int = 5
    steer_oracle: str = "lqr"
    head_oracle: str = "pure_pursuit"
    net: str | None = None
    route: tuple[str, ...] = ()
    vclass: str = "passenger"
    net_sha256: str | None = None
    episodes: int | None = None
    encoder: str = ""
    encoder_sha256: str = ""
    channel_params: tuple[tuple[str, float], ...] = ()
    human: str | None = None
    sac: SACConfig = field(default_factory=SACConfig)
    trainer: str = TRAINERS[0]
    precision: str = "fp32"
    vehicle: str = "dynamic"
    friction: float = 1.0
    highway_env: str = ""

    def __post_init__(self) -> None:
        if self.scenario == PENDULUM_SCENARIO:
            # The pendulum has no car: its runs record the values older run files imply,
            # so their run ids stay as they were.
            object.__setattr__(self, "vehicle", LATER_FIELDS["vehicle"])
            object.__setattr__(self, "friction", LATER_FIELDS["friction"])
        elif self.scenario in HIGHWAY_TRACKS:
            # highway-env's own car (no grip limit: "highway-kinematic", "highway-bicycle")
            # and config; hfbench run refuses an explicit --vehicle or --friction here.
            track = HIGHWAY_TRACKS[self.scenario]
            object.__setattr__(self, "vehicle", track.vehicle)
            object.__setattr__(self, "friction", LATER_FIELDS["friction"])
            object.__setattr__(self, "highway_env", track.describe())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (tuples become lists); the fields of ``LATER_FIELDS`` only when
        set, so the run ids of runs without them stay as they were."""
        data = json.loads(json.dumps(asdict(self)))
        for name, default in LATER_FIELDS.items():
            if getattr(self, name) == default:
                del data[name]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunConfig:
        """Inverse of ``to_dict``."""
        sac = SACConfig(**{**data["sac"], "net_arch": tuple(data["sac"]["net_arch"])})
        known = {f.name for f in fields(cls)}
        # A field a run file lacks was written before it existed: it had the value that
        # ``to_dict`` leaves out (``LATER_FIELDS``), whatever the dataclass default is now.
        values = {**LATER_FIELDS, **{k: v for k, v in data.items() if k in known and k != "sac"}}
        values["route"] = tuple(values.get("route", ()))
        values["channel_params"] = tuple(
            (str(k), float(v)) for k, v in values.get("channel_params", ())
        )
        return cls(**values, sac=sac)

    def run_id(self) -> str:
        """Content hash of the full config (16 hex digits): equal configs share an id."""
        text = json.dumps({"v": CONFIG_VERSION, **self.to_dict()}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def protocol_id(self) -> str:
        """Hash of everything but condition and seed: runs with equal protocol are compared."""
        neutral = replace(self, condition="*", seed=0)
        return neutral.run_id()

    @property
    def budget_unit(self) -> BudgetUnit:
        """Episodes with an episode budget, env steps otherwise."""
        return BudgetUnit.STEPS if self.episodes is None else BudgetUnit.EPISODES

    @property
    def budget(self) -> int:
        """The run's budget in ``budget_unit``: ``episodes``, or ``steps`` without them."""
        return self.steps if self.episodes is None else self.episodes

    def file_name(self) -> str:
        """Name of the run's result file, e.g. ``pendulum__sac__seed0__1a2b....json``."""
        scenario = self.scenario.replace(":", "-")
        return f"{scenario}__{self.condition}__seed{self.seed}__{self.run_id()}.json"


def default_of(name: str) -> Any:
    """``RunConfig``'s default of the field ``name``: what the CLI takes when the option is not
    given, so that the two cannot disagree.

    Raises:
        KeyError: ``name`` is not a field with a plain default (``sac`` has a factory).
    """
    for f in fields(RunConfig):
        if f.name == name and f.default is not MISSING:
            return f.default
    raise KeyError(f"RunConfig has no field {name!r} with a plain default")
