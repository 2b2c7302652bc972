"""Paths of the hardware-bridge tests (a uniquely named module: test modules import it instead
of `conftest`, which other test areas have too)."""
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
VECTORS_PATH = REPO / "test" / "vectors" / "protocol_vectors.json"

for _pkg in ("iajr_hw_bridge", "iajr_sim"):
    try:
        __import__(_pkg)
    except ImportError:  # plain `pytest test/hw_bridge` from a source checkout
        sys.path.insert(0, str(REPO / "src" / _pkg))
