"""Fixtures of the bring-up tests (test/bringup). ROS-free cores run with plain pytest from a
source checkout; tests marked ``ros`` need the built workspace (``scripts/test``).

Helpers shared with the test modules live in ``bringup_helpers.py`` (uniquely named: other
test areas have a ``conftest`` too)."""
import os

import pytest

import bringup_helpers  # noqa: F401  (sets sys.path for a source checkout)

os.environ.setdefault('MPLBACKEND', 'Agg')


@pytest.fixture
def config_dir():
    return bringup_helpers.CONFIG


@pytest.fixture
def spawn():
    """spawn(*cmd) / spawn.shell(line) -> Proc; every process group is killed at teardown."""
    sp = bringup_helpers.Spawner()
    yield sp
    sp.close()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Remember a failed call on the item (test_guide_workflow skips the later steps)."""
    outcome = yield
    rep = outcome.get_result()
    if rep.when == 'call' and rep.failed:
        item.bringup_call_failed = True
