"""The car in the run config: new driving runs record the dynamic car; run files written
before the field existed read as the kinematic car, under their own ids."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hfbench.protocol.builders import driving_config, validate
from hfbench.protocol.config import RunConfig
from hfbench.scenarios.common.errors import UserError

RUNS = Path(__file__).resolve().parents[3] / "results" / "runs"


def test_published_run_files_read_as_the_car_they_drove_with_their_ids() -> None:
    driving = [json.loads(p.read_text()) for p in sorted(RUNS.glob("curvy_loop__*.json"))]
    pendulum = [json.loads(p.read_text()) for p in sorted(RUNS.glob("pendulum__*.json"))[:3]]
    before = [d for d in driving if "vehicle" not in d["config"]]  # before the field existed
    since = [d for d in driving if "vehicle" in d["config"]]
    assert len(before) >= 10 and since and pendulum
    for data in [*before[:10], *pendulum]:
        config = RunConfig.from_dict(data["config"])
        assert config.vehicle == "kinematic"
        assert config.run_id() == data["run_id"]
    for data in since[:10]:
        config = RunConfig.from_dict(data["config"])
        assert config.vehicle == data["config"]["vehicle"] == "dynamic"
        assert config.run_id() == data["run_id"]


def test_new_driving_runs_record_the_dynamic_car_and_the_pendulum_none() -> None:
    driving = RunConfig(scenario="curvy_loop", condition="sac", seed=0, steps=10)
    assert driving.to_dict()["vehicle"] == "dynamic"
    assert RunConfig.from_dict(driving.to_dict()) == driving
    kinematic = RunConfig(
        scenario="curvy_loop", condition="sac", seed=0, steps=10, vehicle="kinematic"
    )
    assert "vehicle" not in kinematic.to_dict() and kinematic.run_id() != driving.run_id()
    wet = RunConfig(scenario="curvy_loop", condition="sac", seed=0, steps=10, friction=0.6)
    assert wet.run_id() != driving.run_id()
    assert driving_config(wet).friction == 0.6 and driving_config(wet).vehicle == "dynamic"
    pendulum = RunConfig(scenario="pendulum", condition="sac", seed=0, steps=10)
    assert "vehicle" not in pendulum.to_dict() and "friction" not in pendulum.to_dict()


@pytest.mark.parametrize(
    "field, value", [("vehicle", "hover"), ("friction", 0.0), ("friction", 3.0)]
)
def test_a_bad_car_is_a_user_error(field: str, value: object) -> None:
    config = RunConfig(scenario="curvy_loop", condition="sac", seed=0, steps=10, **{field: value})
    with pytest.raises(UserError, match=field):
        validate(config)
