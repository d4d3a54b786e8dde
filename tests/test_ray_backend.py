"""``--backend ray`` against a local Ray instance gives the same runs as the local pool."""

import ray

from hfbench.cli import main

from .conftest import TINY_PENDULUM, episode_returns


def test_ray_backend_matches_local_backend(tiny_sweep, tmp_path):
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        assert main([*TINY_PENDULUM, "--backend", "ray", "--out", str(tmp_path)]) == 0
    finally:
        ray.shutdown()
    assert episode_returns(tmp_path) == episode_returns(tiny_sweep)
    assert (tmp_path / "leaderboard.json").exists()
    local = sorted(p.name for p in (tiny_sweep / "policies").glob("*.zip"))
    assert sorted(p.name for p in (tmp_path / "policies").glob("*.zip")) == local
