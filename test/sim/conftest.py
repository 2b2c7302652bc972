"""Shared fixtures for the iajr_sim core tests (ROS-free)."""
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
_SRC = ROOT / 'src' / 'iajr_sim'
if str(_SRC) not in sys.path:
    sys.path.insert(0, str(_SRC))

CONFIG = ROOT / 'config'


@pytest.fixture
def config_dir():
    return CONFIG
