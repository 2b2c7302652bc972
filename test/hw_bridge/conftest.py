"""Shared fixtures of the hardware-bridge tests (ROS-free: protocol codec, firmware core)."""
import json

import pytest

from hw_bridge_paths import VECTORS_PATH


@pytest.fixture(scope="session")
def vectors():
    return json.loads(VECTORS_PATH.read_text())


@pytest.fixture(scope="session")
def firmware_lib():
    """The host build of the firmware core, built on demand (needs make and g++)."""
    from iajr_hw_bridge.firmware_core import load_library
    return load_library()
