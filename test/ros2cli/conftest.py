"""Fixtures for the tests of our ``ros2`` command (tools/ros2cli).

Isolation: the whole run uses one ROS_DOMAIN_ID (IAJR_TEST_DOMAIN_ID, else the runner's
ROS_DOMAIN_ID, else a random one in 1..100) and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, set
in os.environ here so that every child inherits them. Every process is started in its own
session (process group) and the group is killed when the test ends, so nothing stays behind.

The command under test is the source tree (``python -m iajr_ros2cli`` with tools/ros2cli on
PYTHONPATH), not whatever .venv/bin/ros2 was last installed.
"""

import os
import random
import re
import signal
import subprocess
import sys
import threading
import time

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
CLI_SRC = os.path.join(ROOT, 'tools', 'ros2cli')
NODES = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'nodes')

_domain = os.environ.get('IAJR_TEST_DOMAIN_ID') or os.environ.get('ROS_DOMAIN_ID') \
    or str(random.randint(1, 100))
os.environ['ROS_DOMAIN_ID'] = _domain
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ['PYTHONPATH'] = CLI_SRC + os.pathsep + os.environ.get('PYTHONPATH', '')
if CLI_SRC not in sys.path:
    sys.path.insert(0, CLI_SRC)

CLI = [sys.executable, '-m', 'iajr_ros2cli']


def pytest_report_header(config):
    return f'ros2cli tests: ROS_DOMAIN_ID={_domain}, discovery LOCALHOST'


def _kill_group(proc, grace=3.0):
    """SIGINT the process group, then SIGKILL whatever is left after ``grace`` seconds."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGINT)
        except ProcessLookupError:
            pass
        try:
            proc.wait(grace)
        except subprocess.TimeoutExpired:
            pass
    try:  # children of the leader may outlive it
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    try:
        proc.wait(2)
    except subprocess.TimeoutExpired:
        pass


class Proc:
    """A background process whose stdout lines are collected by a reader thread."""

    def __init__(self, cmd, env=None, cwd=None):
        self.cmd = cmd
        self.popen = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=cwd,
            start_new_session=True, bufsize=1)
        self.lines = []
        self.err_lines = []
        self._cond = threading.Condition()
        self._threads = [
            threading.Thread(target=self._read, args=(self.popen.stdout, self.lines),
                             daemon=True),
            threading.Thread(target=self._read, args=(self.popen.stderr, self.err_lines),
                             daemon=True)]
        for t in self._threads:
            t.start()

    @property
    def pid(self):
        return self.popen.pid

    def _read(self, stream, sink):
        for line in stream:
            with self._cond:
                sink.append(line.rstrip('\n'))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    def wait_for(self, pattern, timeout=15.0, count=1):
        """Wait until ``count`` stdout lines match regex ``pattern``; return those lines."""
        rx = re.compile(pattern)
        end = time.monotonic() + timeout
        with self._cond:
            while True:
                hits = [ln for ln in self.lines if rx.search(ln)]
                if len(hits) >= count:
                    return hits
                left = end - time.monotonic()
                if left <= 0 or (self.popen.poll() is not None and
                                 not any(t.is_alive() for t in self._threads)):
                    raise AssertionError(
                        f'{pattern!r} x{count} not seen within {timeout} s from {self.cmd}:\n'
                        f'stdout: {self.lines[-40:]}\nstderr: {self.err_lines[-20:]}')
                self._cond.wait(min(left, 0.2))

    def wait(self, timeout=15.0):
        """Wait for exit; returns the exit code (the readers have drained the pipes)."""
        self.popen.wait(timeout)
        for t in self._threads:
            t.join(5)
        return self.popen.returncode

    @property
    def stdout(self):
        return '\n'.join(self.lines) + ('\n' if self.lines else '')

    @property
    def stderr(self):
        return '\n'.join(self.err_lines) + ('\n' if self.err_lines else '')

    def signal(self, signum):
        self.popen.send_signal(signum)

    def kill(self):
        _kill_group(self.popen)


@pytest.fixture
def spawn():
    """spawn(cmd...) -> Proc; every spawned process group is killed at teardown."""
    procs = []

    def _spawn(*cmd, env=None, cwd=None):
        proc = Proc(list(cmd), env=env, cwd=cwd)
        procs.append(proc)
        return proc

    yield _spawn
    for proc in procs:
        proc.kill()


def node_cmd(script, *args):
    return [sys.executable, os.path.join(NODES, script), *args]


@pytest.fixture
def ros2(spawn):
    """ros2(args..., timeout=30, env=None) -> finished Proc (returncode, stdout, stderr)."""

    def _run(*args, timeout=30.0, env=None):
        proc = spawn(*CLI, *args, env=env)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise AssertionError(f'ros2 {" ".join(args)} did not finish in {timeout} s:\n'
                                 f'{proc.stdout}\n{proc.stderr}')
        return proc

    return _run


@pytest.fixture
def ros2_all(spawn):
    """ros2_all([args...], [args...], ..., timeout=30, env=None) -> finished Procs.

    Runs the commands concurrently: each spends most of its time waiting on discovery."""

    def _run(*arg_lists, timeout=30.0, env=None):
        procs = [spawn(*CLI, *args, env=env) for args in arg_lists]
        end = time.monotonic() + timeout
        for proc, args in zip(procs, arg_lists):
            try:
                proc.wait(max(0.1, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                raise AssertionError(f'ros2 {" ".join(args)} did not finish in {timeout} s:\n'
                                     f'{proc.stdout}\n{proc.stderr}')
        return procs

    return _run


@pytest.fixture
def ros2_bg(spawn):
    """ros2_bg(args...) -> running Proc of our ros2 command (killed at teardown)."""

    def _start(*args, env=None):
        return spawn(*CLI, *args, env=env)

    return _start


def retry_until(fn, check, timeout=20.0):
    """Call ``fn()`` until ``check(result)`` holds (graph results can be incomplete while
    discovery is still going on); returns the last result."""
    end = time.monotonic() + timeout
    while True:
        result = fn()
        if check(result) or time.monotonic() > end:
            return result
