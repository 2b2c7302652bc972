"""End to end in real processes and real time: ``ros2 run`` the sim node and the control node
with the basketball params file, measure the encoder topic with ``ros2 topic hz`` (100 Hz
within 1 %), and stop both with Ctrl-C / SIGTERM: clean exits, 0 % commanded on the way out.
Every process runs in its own session and its group is killed at teardown."""
import os
import re
import shutil
import signal

import pytest

from graph_harness import CONFIG, Proc

pytestmark = pytest.mark.ros

RATE_LINE = r'^average rate: ([0-9.]+)'


@pytest.fixture
def spawn():
    procs = []

    def _spawn(*cmd):
        p = Proc(list(cmd), env=dict(os.environ, PYTHONUNBUFFERED='1',
                                     RCUTILS_LOGGING_BUFFERED_STREAM='0'))
        procs.append(p)
        return p

    yield _spawn
    for p in procs:
        p.stop(grace=3.0)


@pytest.mark.skipif(shutil.which('ros2') is None,
                    reason='ros2 not on PATH: run through scripts/test (source env.sh)')
def test_ros2_run_both_nodes_encoder_at_100_hz_and_clean_exit(spawn):
    params = os.path.join(CONFIG, 'basketball.yaml')
    sim = spawn('ros2', 'run', 'iajr_sim', 'sim_node', '--ros-args', '--params-file', params,
                '-p', 'sim_node.clamp_frame:=true')
    ctl = spawn('ros2', 'run', 'iajr_control', 'control_node', '--ros-args', '--params-file',
                params, '-p', 'control_node.mode:=identify', '-p',
                'control_node.rc.required:=false')
    sim.wait_for(r'simulating the fixed pivot')
    ctl.wait_for(r'basketball: mode identify')
    hz = spawn('ros2', 'topic', 'hz', '/iajr/encoder')
    lines = hz.wait_for(RATE_LINE, timeout=30.0, count=5)    # >= 5 s of data (~500 intervals)
    rate = float(re.search(RATE_LINE, lines[-1]).group(1))
    window = int(re.search(r'window: (\d+)', hz.output.splitlines()[-1]).group(1)) \
        if 'window' in hz.output.splitlines()[-1] else None
    print(f'ros2 topic hz /iajr/encoder: {rate:.3f} Hz (window {window})')
    assert abs(rate - 100.0) <= 1.0, hz.output
    hz.stop()
    # the loop is closed: the controller runs on fresh sensor data and drives the spinner
    echo = spawn('ros2', 'topic', 'echo', '/iajr/controller_state', '--once')
    echo.wait_for(r'^---', timeout=20.0)
    assert re.search(r'^sensors_ok: true', echo.output, re.M), echo.output
    assert re.search(r'^mode: 1', echo.output, re.M)
    assert float(re.search(r'^spinner_velocity: (\S+)', echo.output, re.M).group(1)) > 1.0
    os.killpg(ctl.popen.pid, signal.SIGTERM)
    assert ctl.popen.wait(10) == 0, ctl.output
    assert 'SIGTERM received' in ctl.output and 'stopped: 0 % commanded' in ctl.output
    os.killpg(sim.popen.pid, signal.SIGINT)
    assert sim.popen.wait(10) == 0, sim.output
    assert 'SIGINT received' in sim.output
    assert 'Traceback' not in sim.output + ctl.output


@pytest.mark.skipif(shutil.which('ros2') is None,
                    reason='ros2 not on PATH: run through scripts/test (source env.sh)')
def test_ros2_run_refuses_a_bad_parameter_with_one_clear_line(spawn):
    params = os.path.join(CONFIG, 'basketball.yaml')
    ctl = spawn('ros2', 'run', 'iajr_control', 'control_node', '--ros-args', '--params-file',
                params, '-p', 'control_node.lambda:=20.0')
    sim = spawn('ros2', 'run', 'iajr_sim', 'sim_node', '--ros-args', '--params-file', params,
                '-p', 'sim_node.rate_hz:=-5.0')
    assert ctl.popen.wait(20) == 2 and sim.popen.wait(20) == 2
    ctl._t.join(5)
    sim._t.join(5)
    assert re.search(r"refusing to start: parameter 'control_node.lambda': lambda = 20 "
                     r".*stability bound 9.627", ctl.output), ctl.output
    assert "refusing to start: parameter 'sim_node.rate_hz'" in sim.output, sim.output
    assert 'Traceback' not in ctl.output + sim.output
