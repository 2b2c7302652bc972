"""The same bring-up tools against the simulator instead of the emulated Due: the sim node
publishes the same topics (including iajr/raw_sensors) and clamps the frame on request
(``sim_node.clamp_frame``), so calibrate_ir and bench_identify work unchanged. Real time, in
subprocesses, about 20 s."""
import shutil

import pytest

import bringup_helpers as bh

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip('rclpy', reason='needs the ROS 2 environment (source env.sh)')


def _sim(spawn, robot, *params):
    args = ['ros2', 'run', 'iajr_sim', 'sim_node', '--ros-args', '--params-file', str(robot)]
    for p in params:
        args += ['-p', p]
    proc = spawn(*args)
    proc.wait_for(r'simulating', 20)
    return proc


def test_calibration_on_the_clamped_simulator(spawn, tmp_path):
    from iajr_sim.params import load_config
    robot = tmp_path / 'robot.yaml'
    shutil.copy(bh.CONFIG / 'basketball.yaml', robot)
    truth = load_config(robot).sensors.ir        # the simulated sensor follows the file's curve
    for name, h in (('low', 0.12), ('high', 0.23)):
        sim = _sim(spawn, robot, 'sim_node.clamp_frame:=true', f'sensors.ir.mount_dz:={h}')
        p = spawn('ros2', 'run', 'iajr_bringup', 'calibrate_ir', '--config', str(robot),
                  '--measure-only', '--out', str(tmp_path / f'{name}.json'), '--duration', '2')
        assert p.wait(30) == 0, p.text
        assert '/iajr/raw_sensors (raw)' in p.text
        if name == 'low':     # the fallback: iajr/ir_range inverted with the file's b, m
            q = spawn('ros2', 'run', 'iajr_bringup', 'calibrate_ir', '--config', str(robot),
                      '--measure-only', '--out', str(tmp_path / 'range.json'),
                      '--duration', '2', '--source', 'range')
            assert q.wait(30) == 0, q.text
            assert '/iajr/ir_range (range)' in q.text
            import json
            raw_mean, rng_mean = (json.loads((tmp_path / f).read_text())['average']['mean']
                                  for f in ('low.json', 'range.json'))
            assert rng_mean == pytest.approx(raw_mean, abs=0.5)    # a few counts of noise / sqrt(n)
            inverted = json.loads((tmp_path / 'range.json').read_text())['samples']
            # the ADC counts, up to the float32 rounding of sensor_msgs/Range.range
            assert all(abs(v - round(v)) < 1e-3 for v in inverted)
        sim.interrupt()
        sim.wait(10)
    p = spawn('ros2', 'run', 'iajr_bringup', 'calibrate_ir', '--config', str(robot),
              '--point', str(tmp_path / 'low.json'), '12', '--point', str(tmp_path / 'high.json'),
              '23 cm', '--dry-run', '--plot', str(tmp_path / 'cal.png'))
    assert p.wait(30) == 0, p.text
    import re
    b, m = (float(v) for v in re.search(r'b = (\S+) m, m = (\S+) m count', p.text).groups())
    assert b == pytest.approx(truth.b, rel=0.02) and m == pytest.approx(truth.m, rel=0.02)
    assert robot.read_text() == (bh.CONFIG / 'basketball.yaml').read_text()    # dry run


def test_bench_identification_on_the_clamped_simulator_without_rc(spawn, tmp_path):
    from iajr_bringup.ros_tools import RosSession
    from iajr_control.identification import load_identification
    from iajr_control.plant import spinner_plant
    from iajr_sim.params import load_config
    robot = bh.CONFIG / 'basketball.yaml'
    _sim(spawn, robot, 'sim_node.clamp_frame:=true')
    ctl = spawn('ros2', 'run', 'iajr_control', 'control_node', '--ros-args', '--params-file',
                str(robot))
    ctl.wait_for(r'RC dead-man required', 20)
    out = tmp_path / 'sim_spinner.yaml'
    p = spawn('ros2', 'run', 'iajr_bringup', 'bench_identify', '--omega-d', '8', '--no-rc',
              '--min-duration', '4', '--out', str(out), '--yes')
    assert p.wait(90) == 0, p.text
    assert 'run blue: converged' in p.text      # 0,0,0: the thesis's blue run
    ident = load_identification(out)
    true = spinner_plant(load_config(robot))
    assert ident.a2 == pytest.approx(true.a2, rel=0.03)
    assert ident.a3 == pytest.approx(true.a3, rel=0.05)
    assert abs(ident.a4) < 0.05 * true.a3                 # delta_theta = 0 on this robot
    assert ident.conditions['omega_d'] == 8.0 and ident.conditions['V_b'] == 12.6
    assert 'V_b_measured' in ident.conditions
    # --no-rc lasted only for the run: the node's dead-man requirement is back
    with RosSession('test_probe', ['test_probe'], handle_signals=False) as s:
        got = s.get_parameters('control_node', ['control_node.rc.required',
                                                'control_node.mode'], timeout=10)
    assert got == {'control_node.rc.required': True, 'control_node.mode': 'idle'}
