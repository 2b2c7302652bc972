"""Shared fixtures of the hardware-bridge tests (ROS-free: protocol codec, firmware core)."""
import json
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
try:
    import iajr_hw_bridge  # noqa: F401
except ImportError:  # plain `pytest test/hw_bridge` from a source checkout
    sys.path.insert(0, str(REPO / "src" / "iajr_hw_bridge"))

VECTORS_PATH = REPO / "test" / "vectors" / "protocol_vectors.json"


@pytest.fixture(scope="session")
def vectors():
    return json.loads(VECTORS_PATH.read_text())


@pytest.fixture(scope="session")
def firmware_lib():
    """The host build of the firmware core, built on demand (needs make and g++)."""
    from iajr_hw_bridge.firmware_core import load_library
    return load_library()
