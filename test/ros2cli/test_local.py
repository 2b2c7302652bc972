"""Verbs of our ros2 command that need no ROS graph: help, run, pkg, interface, stepping
aside, and the hz statistics. ``ros2 run`` runs executables of a fake package installed in a
temporary prefix with its own ament index (nothing under src/ is touched)."""

import json
import os
import signal
import stat
import sys
import textwrap

import pytest
from conftest import CLI

pytestmark = pytest.mark.ros


# --------------------------------------------------------------------------- fixtures
def _script(path, body):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f'#!{sys.executable}\n' + textwrap.dedent(body))
    path.chmod(path.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    return path


@pytest.fixture
def fake_prefix(tmp_path):
    """A prefix with packages 'fakepkg' (some executables) and 'emptypkg' (none)."""
    prefix = tmp_path / 'prefix'
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    (index / 'fakepkg').write_text('')
    (index / 'emptypkg').write_text('')
    lib = prefix / 'lib' / 'fakepkg'
    _script(lib / 'echo_args', '''
        import json, sys
        print(json.dumps(sys.argv[1:]), flush=True)
    ''')
    _script(lib / 'exit_with', '''
        import sys
        sys.exit(int(sys.argv[1]))
    ''')
    _script(lib / 'die_by', '''
        import os, sys
        os.kill(os.getpid(), int(sys.argv[1]))
    ''')
    _script(lib / 'traps', '''
        import os, signal, sys, time
        def handler(signum, frame):
            print('got', signal.Signals(signum).name, flush=True)
            sys.exit(40 + signum)
        signal.signal(signal.SIGINT, handler)
        signal.signal(signal.SIGTERM, handler)
        signal.signal(signal.SIGUSR1, handler)
        signal.signal(signal.SIGUSR2, handler)
        print('READY', os.getpid(), flush=True)
        while True:
            time.sleep(0.05)
    ''')
    _script(lib / 'dup', 'print("top")\n')
    _script(lib / 'sub' / 'dup', 'print("sub")\n')
    _script(lib / '.hidden' / 'secret', 'print("no")\n')
    (lib / 'notexec').write_text('print("no")\n')
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = str(prefix) + os.pathsep + env.get('AMENT_PREFIX_PATH', '')
    return prefix, env


# --------------------------------------------------------------------------- help, usage
def test_help_says_it_is_the_iajr_subset(ros2_all):
    *tops, topic, service, param = ros2_all([], ['-h'], ['--help'], ['topic'], ['service'],
                                            ['param'])
    for p in tops:
        assert p.popen.returncode == 0, p.stderr
        assert 'iajr compatible subset of ros2cli' in p.stdout
        for command in ('interface', 'node', 'param', 'pkg', 'run', 'service', 'topic'):
            assert f'\n  {command}' in p.stdout
    for group, verbs in ((topic, ('echo', 'hz', 'info', 'list', 'pub')),
                         (service, ('call', 'list', 'type')),
                         (param, ('dump', 'get', 'list', 'set'))):
        assert group.popen.returncode == 0
        assert group.stdout.startswith(f'usage: ros2 {group.cmd[3]}')
        for verb in verbs:
            assert f'\n  {verb} ' in group.stdout


def test_usage_errors_exit_2(ros2_all):
    missing, window, command, exclusive = ros2_all(
        ['topic', 'echo'], ['topic', 'hz', '/x', '--window', '0'], ['nosuchcommand'],
        ['topic', 'pub', '/x', 'std_msgs/msg/String', '--once', '--times', '3'])
    assert missing.popen.returncode == 2
    assert 'the following arguments are required: topic_name' in missing.stderr
    assert (window.popen.returncode, command.popen.returncode) == (2, 2)
    assert exclusive.popen.returncode == 2 and 'not allowed with argument' in exclusive.stderr


# --------------------------------------------------------------------------- pkg
def test_pkg_executables(ros2_all, fake_prefix):
    prefix, env = fake_prefix
    one, full, empty, missing, every, pkg_prefix, pkg_list = ros2_all(
        ['pkg', 'executables', 'fakepkg'], ['pkg', 'executables', 'fakepkg', '--full-path'],
        ['pkg', 'executables', 'emptypkg'], ['pkg', 'executables', 'nosuchpkg'],
        ['pkg', 'executables'], ['pkg', 'prefix', 'fakepkg'], ['pkg', 'list'], env=env)
    assert one.popen.returncode == 0, one.stderr
    # Sorted by full path: lib/fakepkg/sub/dup comes before lib/fakepkg/traps.
    assert one.stdout.splitlines() == [
        'fakepkg die_by', 'fakepkg dup', 'fakepkg echo_args', 'fakepkg exit_with',
        'fakepkg dup', 'fakepkg traps']
    lib = prefix / 'lib' / 'fakepkg'
    assert full.stdout.splitlines() == sorted(
        [str(lib / n) for n in ('die_by', 'dup', 'echo_args', 'exit_with', 'traps')]
        + [str(lib / 'sub' / 'dup')])
    assert (empty.popen.returncode, empty.stdout) == (0, '')
    assert (missing.popen.returncode, missing.stderr) == (1, "Package 'nosuchpkg' not found\n")
    lines = every.stdout.splitlines()
    assert 'fakepkg traps' in lines and lines == sorted(lines, key=lambda ln: ln.split()[0])
    assert pkg_prefix.stdout == f'{prefix}\n'
    assert 'fakepkg' in pkg_list.stdout.splitlines()


# --------------------------------------------------------------------------- run
def test_run_passes_arguments_verbatim(ros2, fake_prefix):
    _, env = fake_prefix
    argv = ['a b', '--ros-args', '-p', 'x:=1', '-r', '__node:=n', '--prefix', '-h', '']
    p = ros2('run', 'fakepkg', 'echo_args', *argv, env=env)
    assert p.popen.returncode == 0, p.stderr
    assert json.loads(p.stdout) == argv


def test_run_prefix_command(ros2, fake_prefix):
    prefix, env = fake_prefix
    p = ros2('run', '--prefix', f'{sys.executable} -c "import sys; print(sys.argv[1:])"',
             'fakepkg', 'echo_args', 'x', env=env)
    assert p.popen.returncode == 0, p.stderr
    assert p.stdout.strip() == repr([str(prefix / 'lib' / 'fakepkg' / 'echo_args'), 'x'])


def test_run_lookup_errors(ros2_all, fake_prefix):
    prefix, env = fake_prefix
    nopkg, noexe, hidden, notexec, empty, dup = ros2_all(
        ['run', 'nosuchpkg', 'x'], ['run', 'fakepkg', 'nosuchexe'], ['run', 'fakepkg', 'secret'],
        ['run', 'fakepkg', 'notexec'], ['run', 'emptypkg', 'x'], ['run', 'fakepkg', 'dup'],
        env=env)
    assert (nopkg.popen.returncode, nopkg.stdout, nopkg.stderr) == (
        1, '', "Package 'nosuchpkg' not found\n")
    for p in (noexe, hidden, notexec, empty):
        assert (p.popen.returncode, p.stderr) == (1, 'No executable found\n'), p.cmd
    lib = prefix / 'lib' / 'fakepkg'
    assert dup.popen.returncode == 1
    assert dup.stderr == f'Multiple executables found:\n- {lib / "dup"}\n- {lib / "sub" / "dup"}\n'


def test_run_exit_codes(ros2_all, fake_prefix):
    _, env = fake_prefix
    ok, three, killed, interrupted = ros2_all(
        ['run', 'fakepkg', 'exit_with', '0'], ['run', 'fakepkg', 'exit_with', '3'],
        ['run', 'fakepkg', 'die_by', str(int(signal.SIGKILL))],
        ['run', 'fakepkg', 'die_by', str(int(signal.SIGINT))], env=env)
    assert (ok.popen.returncode, ok.stdout) == (0, '')
    assert (three.popen.returncode, three.stdout) == (
        3, '[ros2run]: Process exited with failure 3\n')
    assert killed.popen.returncode == 256 - signal.SIGKILL
    assert killed.stdout == f'[ros2run]: {signal.strsignal(signal.SIGKILL)}\n'
    assert interrupted.popen.returncode == 256 - signal.SIGINT
    assert interrupted.stdout == '[ros2run]: Interrupt\n'


@pytest.mark.parametrize('signum', [signal.SIGTERM, signal.SIGINT, signal.SIGUSR1,
                                    signal.SIGUSR2])
def test_run_forwards_signals_to_the_child(ros2_bg, fake_prefix, signum):
    _, env = fake_prefix
    p = ros2_bg('run', 'fakepkg', 'traps', env=env)
    child_pid = int(p.wait_for(r'^READY \d+')[0].split()[1])
    assert child_pid != p.pid
    p.signal(signum)  # to `ros2` only, not to its process group
    assert p.wait(10) == 40 + signum
    assert p.lines == [f'READY {child_pid}', f'got {signal.Signals(signum).name}',
                       f'[ros2run]: Process exited with failure {40 + signum}']


# --------------------------------------------------------------------------- interface
def test_interface_show_expands_nested_types(ros2):
    p = ros2('interface', 'show', 'std_msgs/msg/Header')
    assert p.popen.returncode == 0, p.stderr
    from ament_index_python import get_package_share_directory
    with open(os.path.join(get_package_share_directory('std_msgs'), 'msg', 'Header.msg')) as f:
        header_lines = [ln.rstrip() for ln in f]
    lines = p.stdout.splitlines()
    i = lines.index('builtin_interfaces/Time stamp')
    assert lines[:i + 1] == header_lines[:header_lines.index('builtin_interfaces/Time stamp') + 1]
    # Nested definition: one tab deeper, fields only (no comments, no blank lines).
    assert lines[i + 1:i + 3] == ['\tint32 sec', '\tuint32 nanosec']
    assert lines[i + 3:] == header_lines[header_lines.index('builtin_interfaces/Time stamp') + 1:]


def test_interface_show_no_comments_srv_and_errors(ros2_all):
    rng, srv_bare, srv, two_parts, nopkg, nomsg = ros2_all(
        ['interface', 'show', 'sensor_msgs/msg/Range', '--no-comments'],
        ['interface', 'show', 'std_srvs/srv/SetBool', '--no-comments'],
        ['interface', 'show', 'std_srvs/srv/SetBool'],
        ['interface', 'show', 'std_msgs/String'],
        ['interface', 'show', 'nosuchpkg/msg/X'],
        ['interface', 'show', 'std_msgs/msg/NoSuch'])
    assert rng.popen.returncode == 0, rng.stderr
    assert rng.stdout.splitlines() == [
        'std_msgs/Header header', '\tbuiltin_interfaces/Time stamp', '\t\tint32 sec',
        '\t\tuint32 nanosec', '\tstring frame_id', 'uint8 ULTRASOUND=0', 'uint8 INFRARED=1',
        'uint8 radiation_type', 'float32 field_of_view', 'float32 min_range',
        'float32 max_range', 'float32 range', 'float32 variance']
    assert srv_bare.stdout.splitlines() == ['bool data', '---', 'bool success', 'string message']
    assert srv.stdout.splitlines() == [
        'bool data # e.g. for hardware enabling / disabling', '---',
        'bool success   # indicate successful run of triggered service',
        'string message # informational, e.g. for error messages']
    assert (two_parts.popen.returncode, two_parts.stderr) == (
        1, "Invalid name 'std_msgs/String'. Expected three parts separated by '/'\n")
    assert (nopkg.popen.returncode, nopkg.stderr) == (1, "Unknown package 'nosuchpkg'\n")
    assert nomsg.popen.returncode == 1
    assert nomsg.stderr.startswith("Could not find the interface '") and \
        nomsg.stderr.endswith("share/std_msgs/msg/NoSuch.msg'\n")


# --------------------------------------------------------------------------- stepping aside
def test_hands_over_to_a_real_ros2_later_on_path(tmp_path):
    import subprocess
    from iajr_ros2cli.cli import find_other_ros2
    ours = tmp_path / 'venv' / 'bin' / 'ros2'
    _script(ours, 'from iajr_ros2cli.cli import main\nimport sys\nsys.exit(main())\n')
    other_iajr = _script(tmp_path / 'other' / 'ros2', '# iajr_ros2cli copy\n')
    real = _script(tmp_path / 'opt' / 'ros2', '''
        import json, sys
        print(json.dumps(['REAL'] + sys.argv[1:]))
    ''')
    path = os.pathsep.join(str(p.parent) for p in (ours, other_iajr, real))
    assert find_other_ros2(path, me=str(ours)) == str(real)
    assert find_other_ros2(os.pathsep.join([str(ours.parent), str(other_iajr.parent)]),
                           me=str(ours)) is None
    env = dict(os.environ, PATH=path + os.pathsep + os.environ['PATH'])
    env.pop('IAJR_ROS2_DELEGATED', None)
    out = subprocess.run([str(ours), 'topic', 'list', '-t'], env=env, capture_output=True,
                         text=True, timeout=30)
    assert json.loads(out.stdout) == ['REAL', 'topic', 'list', '-t']
    # No other ros2: ours answers.
    env['PATH'] = str(ours.parent) + os.pathsep + os.environ['PATH']
    out = subprocess.run([str(ours), '-h'], env=env, capture_output=True, text=True,
                         timeout=30)
    assert 'iajr compatible subset' in out.stdout


# --------------------------------------------------------------------------- hz statistics
def test_hz_statistics_and_report_cadence(capsys):
    from iajr_ros2cli.topic import TopicHz
    hz = TopicHz(clock=None, window_size=10000)
    period = 20_000_000  # 50 Hz in ns, with a +-1 ms alternating jitter
    t = 5_000_000_000
    printed = []
    for k in range(152):
        hz.add(t)
        report = hz.get_hz()
        if report is not None:
            printed.append((k, report))
        t += period + (1_000_000 if k % 2 else -1_000_000)
    # The first message starts the clock, the first interval only arms the reporter, then one
    # report per second of message time.
    assert [k for k, _ in printed] == [51, 101, 151]
    rate, dmin, dmax, std, window = printed[0][1]
    assert window == 51
    intervals = [period - 1_000_000 if k % 2 == 0 else period + 1_000_000 for k in range(51)]
    mean = sum(intervals) / 51
    assert rate == pytest.approx(1e9 / mean)
    assert (dmin, dmax) == pytest.approx((0.019, 0.021))
    assert std == pytest.approx(
        (sum((x - mean) ** 2 for x in intervals) / 51) ** 0.5 * 1e-9)
    hz.print_hz()  # nothing new yet: no output
    assert capsys.readouterr().out == ''


def test_hz_window_and_print_format(capsys):
    from iajr_ros2cli.topic import TopicHz
    hz = TopicHz(clock=None, window_size=3)
    for k in range(12):
        hz.add(1_000_000_000 + k * 250_000_000)  # 4 Hz
    hz.last_printed_tn = 1  # armed long ago
    hz.print_hz()
    assert capsys.readouterr().out == (
        'average rate: 4.000\n\tmin: 0.250s max: 0.250s std dev: 0.00000s window: 3\n')


def test_console_script_is_ours_if_installed():
    venv_ros2 = os.path.join(os.path.dirname(sys.executable), 'ros2')
    if not os.path.exists(venv_ros2):
        pytest.skip('no ros2 in this interpreter\'s bin/ (a real ros2 exists, or scripts/setup '
                    'has not installed ours)')
    with open(venv_ros2, 'rb') as f:
        assert b'iajr_ros2cli' in f.read(4096)
    assert CLI[1:] == ['-m', 'iajr_ros2cli']
