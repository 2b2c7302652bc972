"""The vectorised ``mode_names`` of each model agrees with its scalar ``mode_name``."""
import itertools

import numpy as np
import pytest

from iajr_sim.params import default_config
from iajr_sim.simulator import make_model


@pytest.mark.parametrize('robot', ['fixed_pivot', 'basketball', 'tapping'])
def test_mode_names_match_mode_name(robot):
    model = make_model(default_config(robot))
    k = len(model.mode_fields)
    combos = list(itertools.product([0.0, 1.0], repeat=k))
    N = len(combos)
    mode = tuple(np.array([c[j] for c in combos]) for j in range(k))
    names = model.mode_names(mode, N)
    assert names.shape == (N,)
    assert list(names) == [model.mode_name(c) for c in combos]
    if k:
        assert len(set(names)) > 1      # the modes are told apart
