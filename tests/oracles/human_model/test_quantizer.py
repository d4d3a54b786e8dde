"""The discrete encoding: equal bins, output the bin centre."""

import numpy as np
import pytest

from hfbench.oracles.human_model.quantizer import Quantizer


def test_every_value_maps_to_one_of_exactly_50_centres():
    q = Quantizer(-1.0, 1.0, 50)
    values = np.linspace(-1.5, 1.5, 100_001)
    out = q(values)
    assert set(np.unique(out)) <= set(q.centres)
    assert np.unique(out).size == 50
    assert np.all(np.abs(out - np.clip(values, -1, 1)) <= q.width / 2 + 1e-12)


def test_identity_on_centres():
    q = Quantizer(-3.0, 3.0, 50)
    assert np.array_equal(q(q.centres), q.centres)


def test_centres_and_width():
    q = Quantizer(-1.0, 1.0, 4)
    assert q.width == pytest.approx(0.5)
    assert q.centres == pytest.approx([-0.75, -0.25, 0.25, 0.75])
    assert q(np.array([-1.0, -0.51, -0.49, 0.0, 0.99, 1.0])) == pytest.approx(
        [-0.75, -0.75, -0.25, 0.25, 0.75, 0.75]
    )


def test_rejects_bad_ranges():
    with pytest.raises(ValueError):
        Quantizer(1.0, -1.0, 10)
    with pytest.raises(ValueError):
        Quantizer(-1.0, 1.0, 0)
