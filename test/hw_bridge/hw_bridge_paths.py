"""Paths of the hardware-bridge tests (a uniquely named module: test modules import it instead
of `conftest`, which other test areas have too)."""
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
VECTORS_PATH = REPO / "test" / "vectors" / "protocol_vectors.json"

try:
    import iajr_hw_bridge  # noqa: F401
except ImportError:  # plain `pytest test/hw_bridge` from a source checkout
    sys.path.insert(0, str(REPO / "src" / "iajr_hw_bridge"))
