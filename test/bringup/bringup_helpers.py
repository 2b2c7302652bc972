"""Paths and small helpers of the bring-up tests (a uniquely named module)."""
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / 'config'
DOCS = REPO / 'docs'

for _pkg in ('iajr_bringup', 'iajr_sim', 'iajr_control', 'iajr_hw_bridge'):
    try:
        __import__(_pkg)
    except ImportError:  # plain `pytest test/bringup` from a source checkout
        sys.path.insert(0, str(REPO / 'src' / _pkg))
