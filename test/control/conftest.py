"""Shared helpers of the control-core tests (ROS-free)."""
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
for pkg in ('iajr_sim', 'iajr_control'):
    try:
        __import__(pkg)
    except ImportError:  # plain `pytest test/control` from a source checkout
        sys.path.insert(0, str(REPO / 'src' / pkg))


@pytest.fixture(scope='session')
def fixed_cfg():
    from iajr_sim.params import default_config
    return default_config('fixed_pivot')


@pytest.fixture(scope='session')
def bb_cfg():
    from iajr_sim.params import default_config
    return default_config('basketball')


@pytest.fixture(scope='session')
def tap_cfg():
    from iajr_sim.params import default_config
    return default_config('tapping', 'thesis_ch2')
