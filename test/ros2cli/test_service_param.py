"""``ros2 service`` and ``ros2 param`` against real nodes in other processes (DDS on localhost).

Two instances of test/ros2cli/nodes/param_server.py (plain rclpy) run for the whole module:
``/cli_param_node`` (read only: get, list, dump expect its declared values) and ``/zz/alpha``
(the set and rate tests change or call it). Expected texts are written out by hand from
ros2cli's rules and the test node's declared values, or built from the generated message
classes' own ``repr`` (what ros2cli prints), never captured from our command.
"""

import math
import os
import re
import signal
import subprocess

import pytest
import yaml
from conftest import CLI, ROOT, Proc, node_cmd, retry_until

pytestmark = pytest.mark.ros

NODE = '/cli_param_node'
ALPHA = '/zz/alpha'
STD_SERVICES = {  # every rclpy node of Jazzy offers these
    'describe_parameters': 'rcl_interfaces/srv/DescribeParameters',
    'get_parameter_types': 'rcl_interfaces/srv/GetParameterTypes',
    'get_parameters': 'rcl_interfaces/srv/GetParameters',
    'get_type_description': 'type_description_interfaces/srv/GetTypeDescription',
    'list_parameters': 'rcl_interfaces/srv/ListParameters',
    'set_parameters': 'rcl_interfaces/srv/SetParameters',
    'set_parameters_atomically': 'rcl_interfaces/srv/SetParametersAtomically',
}
OWN_SERVICES = {'enable': 'std_srvs/srv/SetBool',
                'set_camera_info': 'sensor_msgs/srv/SetCameraInfo'}
HIDDEN_SERVICE = ('_hidden_reset', 'std_srvs/srv/Empty')
PARAMS = sorted(['blob', 'count', 'counts', 'dyn', 'flag', 'flags', 'gain', 'gains', 'label',
                 'labels', 'nested.inner.value', 'ro', 'start_type_description_service',
                 'use_sim_time'])
WAITING = 'waiting for service to become available...'


@pytest.fixture(scope='module')
def servers():
    procs = [Proc(node_cmd('param_server.py')),
             Proc(node_cmd('param_server.py', '--ros-args', '-r', '__node:=alpha',
                           '-r', '__ns:=/zz'))]
    try:
        for p in procs:
            p.wait_for('^READY$')
        yield procs
    finally:
        for p in procs:
            p.kill()


def _services(node, hidden=False, types=False):
    entries = dict(STD_SERVICES, **OWN_SERVICES)
    if hidden:
        entries[HIDDEN_SERVICE[0]] = HIDDEN_SERVICE[1]
    return [f'{node}/{name}' + (f' [{t}]' if types else '')
            for name, t in sorted(entries.items())]


def _ours(proc):
    return [ln for ln in proc.stdout.splitlines()
            if ln.startswith((NODE + '/', ALPHA + '/'))]


def _strip_waiting(text):
    """ros2cli prints the waiting line only when the server is not matched yet at start."""
    return text[len(WAITING) + 1:] if text.startswith(WAITING + '\n') else text


def _call_output(request, response):
    return 'requester: making request: %r\n\nresponse:\n%r\n\n' % (request, response)


# --------------------------------------------------------------------------- service list/type
def test_service_list_forms(servers, ros2_all):
    # Sorted by full name: /cli_param_node/... before /zz/alpha/...
    expected = [
        _services(NODE) + _services(ALPHA),
        _services(NODE, types=True) + _services(ALPHA, types=True),
        _services(NODE, hidden=True) + _services(ALPHA, hidden=True),
        _services(NODE, hidden=True) + _services(ALPHA, hidden=True)]

    def run():
        return ros2_all(['service', 'list'], ['service', 'list', '-t'],
                        ['service', 'list', '--include-hidden-services'],
                        ['service', '-a', 'list'], ['service', 'list', '-c'])

    procs = retry_until(run, lambda ps: [_ours(p) for p in ps[:4]] == expected
                        and ps[4].stdout.strip() == str(len(ps[0].stdout.splitlines())))
    for p in procs:
        assert p.popen.returncode == 0, p.stderr
    assert [_ours(p) for p in procs[:4]] == expected
    # Nothing hidden without the option, whoever else is in the graph.
    assert not [ln for ln in procs[0].stdout.splitlines() if '/_' in ln]
    assert procs[4].stdout == f'{len(procs[0].stdout.splitlines())}\n'


def test_service_type(servers, ros2_all):
    known, hidden_all = ros2_all(
        ['service', 'type', NODE + '/enable'],
        ['service', '--include-hidden-services', 'type', NODE + '/_hidden_reset'])
    assert (known.popen.returncode, known.stdout) == (0, 'std_srvs/srv/SetBool\n')
    assert (hidden_all.popen.returncode, hidden_all.stdout) == (0, 'std_srvs/srv/Empty\n')


def test_unknown_nodes_and_services(servers, ros2_all):
    """Everything that looks for something absent, at once (each looks for the whole
    discovery grace before giving up)."""
    hidden, unknown, *no_node = ros2_all(
        ['service', 'type', NODE + '/_hidden_reset'],
        ['service', 'type', '/no/such/service'],
        ['param', 'list', '/no_such_node'],
        ['param', 'get', '/no_such_node', 'gain'],
        ['param', 'set', '/no_such_node', 'x', '1'],
        ['param', 'dump', '/no_such_node'])
    for p in (hidden, unknown):  # ros2cli: exit 1, nothing printed
        assert (p.popen.returncode, p.stdout, p.stderr) == (1, '', '')
    for p in no_node:
        assert (p.popen.returncode, p.stdout, p.stderr) == (1, '', 'Node not found\n'), p.cmd


# --------------------------------------------------------------------------- service call
def test_service_call_prints_request_and_response(servers, ros2_all):
    from sensor_msgs.srv import SetCameraInfo
    from std_srvs.srv import Empty, SetBool
    camera, enable, default, hidden, relative = ros2_all(
        ['service', 'call', NODE + '/set_camera_info', 'sensor_msgs/srv/SetCameraInfo',
         '{camera_info: {header: {frame_id: cam}, width: 640, height: 480, '
         'd: [0.1, -0.2], k: [1, 0, 0, 0, 1, 0, 0, 0, 1]}}'],
        ['service', 'call', NODE + '/enable', 'std_srvs/srv/SetBool', '{data: true}'],
        ['service', 'call', NODE + '/enable', 'std_srvs/SetBool'],
        ['service', 'call', NODE + '/_hidden_reset', 'std_srvs/srv/Empty'],
        ['service', 'call', NODE[1:] + '/enable', 'std_srvs/srv/SetBool', 'data: true'])
    for p in (camera, enable, default, hidden, relative):
        assert p.popen.returncode == 0, p.stderr
    # Written out by hand: the repr of the generated classes (what ros2cli prints).
    assert _strip_waiting(enable.stdout) == (
        'requester: making request: std_srvs.srv.SetBool_Request(data=True)\n\n'
        'response:\n'
        "std_srvs.srv.SetBool_Response(success=True, message='enabled: True')\n\n")
    assert _strip_waiting(relative.stdout) == _strip_waiting(enable.stdout)
    assert _strip_waiting(default.stdout) == _call_output(
        SetBool.Request(data=False), SetBool.Response(success=False, message='enabled: False'))
    assert _strip_waiting(hidden.stdout) == _call_output(Empty.Request(), Empty.Response())
    # Nested request: ints coerced to the float64[9] k, sequences, nested header.
    request = SetCameraInfo.Request()
    request.camera_info.header.frame_id = 'cam'
    request.camera_info.width, request.camera_info.height = 640, 480
    request.camera_info.d = [0.1, -0.2]
    request.camera_info.k = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    response = SetCameraInfo.Response(
        success=True,
        status_message='640x480 cam d=[0.1, -0.2] k=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]')
    assert _strip_waiting(camera.stdout) == _call_output(request, response)


def test_service_call_values_from_stdin(servers):
    p = subprocess.run([*CLI, 'service', 'call', '--stdin', NODE + '/enable',
                        'std_srvs/srv/SetBool'], input='data: true\n', capture_output=True,
                       text=True, timeout=30, start_new_session=True)
    assert p.returncode == 0, p.stderr
    assert "message='enabled: True'" in p.stdout


def test_service_call_waits_for_the_service(spawn, ros2_bg):
    call = ros2_bg('service', 'call', '/late_node/enable', 'std_srvs/srv/SetBool',
                   '{data: true}')
    call.wait_for('^' + re.escape(WAITING) + '$')
    assert call.popen.poll() is None  # still waiting: no timeout, as ros2cli
    spawn(*node_cmd('param_server.py', '--ros-args', '-r', '__node:=late_node'))
    assert call.wait(30) == 0, call.stderr
    assert call.stdout.endswith(
        "std_srvs.srv.SetBool_Response(success=True, message='enabled: True')\n\n")


def test_service_call_repeats_at_the_rate_until_ctrl_c(servers, ros2_bg):
    alpha = servers[1]
    before = len([ln for ln in alpha.lines if ln.startswith('CALL enable ')])
    call = ros2_bg('service', 'call', ALPHA + '/enable', 'std_srvs/srv/SetBool',
                   '{data: true}', '-r', '10')
    call.wait_for('^response:$', count=4)
    call.signal(signal.SIGINT)
    assert call.wait(10) == 2  # ros2cli: Ctrl-C exits 2
    times = [float(ln.split()[2]) for ln in alpha.lines if ln.startswith('CALL enable ')]
    times = times[before:]
    assert len(times) >= 4
    gaps = [b - a for a, b in zip(times, times[1:])]
    assert min(gaps) > 0.07, gaps  # paced at 10 Hz, not back to back


def test_service_call_errors(ros2_all):
    invalid, not_srv, bad_field, rate, missing, bad_yaml = ros2_all(
        ['service', 'call', '/x', 'no_such_pkg/srv/Nope'],
        ['service', 'call', '/x', 'std_msgs/msg/String'],
        ['service', 'call', '/x', 'std_srvs/srv/SetBool', '{no_such_field: 1}'],
        ['service', 'call', '/x', 'std_srvs/srv/SetBool', '-r', '0'],
        ['service', 'call', '/x'],
        ['service', 'call', '/x', 'std_srvs/srv/SetBool', '{data: [unclosed'])
    assert (invalid.popen.returncode, invalid.stderr) == (
        1, 'The passed service type is invalid\n')
    assert (not_srv.popen.returncode, not_srv.stderr) == (
        1, 'The passed type is not a service\n')
    assert bad_field.popen.returncode == 1
    assert bad_field.stderr.startswith('Failed to populate field: ')
    assert 'no_such_field' in bad_field.stderr
    assert (rate.popen.returncode, rate.stderr) == (1, 'rate must be greater than zero\n')
    assert missing.popen.returncode == 2
    assert 'the following arguments are required: service_type' in missing.stderr
    assert bad_yaml.popen.returncode == 1 and 'Traceback' not in bad_yaml.stderr
    for p in (invalid, not_srv, bad_field, rate, bad_yaml):
        assert WAITING not in p.stdout  # failed before calling


# --------------------------------------------------------------------------- param list
def test_param_list_forms(servers, ros2_all):
    one, prefixes, typed, filtered = ros2_all(
        ['param', 'list', NODE[1:]],
        ['param', 'list', NODE, '--param-prefixes', 'nested', 'gain'],
        ['param', 'list', NODE, '--param-type'],
        ['param', 'list', ALPHA, '--filter', '^c'])
    for p in (one, prefixes, typed, filtered):
        assert p.popen.returncode == 0, p.stderr
    assert one.stdout.splitlines() == [f'  {n}' for n in PARAMS]
    # A prefix matches the name itself or 'prefix.'...: 'gains' is not under 'gain'.
    assert prefixes.stdout.splitlines() == ['  gain', '  nested.inner.value']
    types = {'blob': 'byte array', 'count': 'integer', 'counts': 'integer array',
             'dyn': 'not set', 'flag': 'boolean', 'flags': 'boolean array', 'gain': 'double',
             'gains': 'double array', 'label': 'string', 'labels': 'string array',
             'nested.inner.value': 'double', 'ro': 'double',
             'start_type_description_service': 'boolean', 'use_sim_time': 'boolean'}
    assert typed.stdout.splitlines() == [f'  {n} (type: {types[n]})' for n in PARAMS]
    assert filtered.stdout.splitlines() == ['  count', '  counts']


def _blocks(text):
    blocks, current = {}, None
    for line in text.splitlines():
        if not line.startswith('  '):
            current = blocks.setdefault(line.rstrip(':'), [])
            blocks.setdefault('order', []).append(line.rstrip(':'))
        else:
            current.append(line)
    return blocks


def test_param_list_of_every_node(servers, ros2):
    p = retry_until(lambda: ros2('param', 'list'),
                    lambda p: {NODE, ALPHA} <= set(_blocks(p.stdout)))
    assert p.popen.returncode == 0, p.stderr
    blocks = _blocks(p.stdout)
    assert blocks[NODE] == blocks[ALPHA] == [f'  {n}' for n in PARAMS]
    # ros2cli sorts NodeName(name, namespace, full_name): /zz/alpha before /cli_param_node.
    order = [n for n in blocks['order'] if n in (NODE, ALPHA)]
    assert order == [ALPHA, NODE]


# --------------------------------------------------------------------------- param get
def test_param_get_every_type(servers, ros2_all):
    expected = {
        'flag': 'Boolean value is: True', 'count': 'Integer value is: 7',
        'gain': 'Double value is: 2.5', 'label': 'String value is: idle',
        'blob': "Byte values are: [b'\\x01', b'\\xff']",
        'flags': 'Boolean values are: [True, False]',
        'counts': 'Integer values are: [1, 2, 3]', 'gains': 'Double values are: [0.5, 1.5]',
        'labels': "String values are: ['a', 'b']",
        'nested.inner.value': 'Double value is: 1.25', 'dyn': 'Parameter not set.'}
    names = list(expected)
    procs = ros2_all(*[['param', 'get', NODE, n] for n in names[:6]])
    procs += ros2_all(*[['param', 'get', NODE, n] for n in names[6:]])
    for name, p in zip(names, procs):
        assert (p.popen.returncode, p.stdout, p.stderr) == (0, expected[name] + '\n', ''), name
    hide, undeclared = ros2_all(
        ['param', 'get', NODE[1:], 'gain', '--hide-type'],
        ['param', 'get', NODE, 'no_such_param'])
    assert (hide.popen.returncode, hide.stdout) == (0, '2.5\n')
    # An undeclared name gets no value back: ros2cli's error, exit 1.
    assert (undeclared.popen.returncode, undeclared.stdout, undeclared.stderr) == (
        1, '', 'Parameter not set\n')


# --------------------------------------------------------------------------- param set
def test_param_set_reports_the_nodes_verdict(servers, ros2_all):
    ok, refused, empty, array, flag, read_only = ros2_all(
        ['param', 'set', ALPHA, 'gain', '7.5'],
        ['param', 'set', ALPHA, 'gain', '50.0'],
        ['param', 'set', ALPHA, 'label', ''],
        ['param', 'set', ALPHA, 'counts', '[4, 5]'],
        ['param', 'set', ALPHA, 'flag', 'false'],
        ['param', 'set', ALPHA, 'ro', '2.0'])
    for p in (ok, array, flag):
        assert (p.popen.returncode, p.stdout, p.stderr) == (
            0, 'Set parameter successful\n', ''), p.cmd
    # Refusals go to stderr with the node's reason; ros2cli still exits 0.
    assert (refused.popen.returncode, refused.stdout, refused.stderr) == (
        0, '', 'Setting parameter failed: gain = 50.0 is outside [0.0, 10.0]\n')
    assert (empty.popen.returncode, empty.stderr) == (
        0, 'Setting parameter failed: label must not be empty\n')
    assert read_only.popen.returncode == 0
    assert read_only.stderr.startswith('Setting parameter failed: ')
    assert 'read-only' in read_only.stderr
    gain, counts, flag, label, ro = ros2_all(
        *[['param', 'get', ALPHA, n] for n in ('gain', 'counts', 'flag', 'label', 'ro')])
    assert gain.stdout == 'Double value is: 7.5\n'
    assert counts.stdout == 'Integer values are: [4, 5]\n'
    assert flag.stdout == 'Boolean value is: False\n'
    assert label.stdout == 'String value is: idle\n'
    assert ro.stdout == 'Double value is: 1.0\n'


def test_param_usage_errors_exit_2(ros2_all):
    no_value, no_name = ros2_all(['param', 'set', NODE, 'gain'], ['param', 'get', NODE])
    assert no_value.popen.returncode == no_name.popen.returncode == 2
    assert 'the following arguments are required: value' in no_value.stderr
    assert 'the following arguments are required: parameter_name' in no_name.stderr


# --------------------------------------------------------------------------- param dump
def test_param_dump_yaml(servers, ros2):
    dump = ros2('param', 'dump', NODE[1:])
    assert dump.popen.returncode == 0, dump.stderr
    # PyYAML's default dump (keys sorted, block style, bytes as !!binary), then print's newline.
    assert dump.stdout == (
        '/cli_param_node:\n'
        '  ros__parameters:\n'
        '    blob:\n'
        '    - !!binary |\n'
        '      AQ==\n'
        '    - !!binary |\n'
        '      /w==\n'
        '    count: 7\n'
        '    counts:\n'
        '    - 1\n'
        '    - 2\n'
        '    - 3\n'
        '    dyn: null\n'
        '    flag: true\n'
        '    flags:\n'
        '    - true\n'
        '    - false\n'
        '    gain: 2.5\n'
        '    gains:\n'
        '    - 0.5\n'
        '    - 1.5\n'
        '    label: idle\n'
        '    labels:\n'
        '    - a\n'
        '    - b\n'
        '    nested:\n'
        '      inner:\n'
        '        value: 1.25\n'
        '    ro: 1.0\n'
        '    start_type_description_service: true\n'
        '    use_sim_time: false\n'
        '\n')


# --------------------------------------------------------------------------- the control node
def test_control_node_steered_at_run_time(spawn, ros2_all):
    """The README's run-time commands on the real control node (basketball parameters)."""
    with open(os.path.join(ROOT, 'config', 'basketball.yaml')) as f:
        config = yaml.safe_load(f)['/**']['ros__parameters']['control_node']
    spawn(*CLI, 'run', 'iajr_control', 'control_node', '--ros-args', '--params-file',
          os.path.join(ROOT, 'config', 'basketball.yaml'))
    node = '/control_node'
    wait = ['--timeout', '30']  # the node imports scipy & co. before it appears
    get_lambda, refused, mode = ros2_all(
        ['param', 'get', node, 'control_node.lambda', *wait],
        ['param', 'set', node, 'control_node.lambda', '50.0', *wait],
        ['service', 'call', node + '/set_mode', 'iajr_msgs/srv/SetMode', '{mode: identify}'],
        timeout=60)
    assert get_lambda.stdout == f'Double value is: {float(config["lambda"])!r}\n'
    assert refused.popen.returncode == 0 and refused.stdout == ''
    assert refused.stderr.startswith(
        "Setting parameter failed: parameter 'control_node.lambda': ")
    found = re.search(r'stability bound ([0-9.]+)', refused.stderr)
    assert found, refused.stderr
    bound = float(found.group(1))
    assert float(config['lambda']) < bound < 50.0
    assert mode.popen.returncode == 0, mode.stderr
    out = _strip_waiting(mode.stdout)
    assert out.startswith(
        "requester: making request: iajr_msgs.srv.SetMode_Request(mode='identify')\n\n"
        'response:\niajr_msgs.srv.SetMode_Response(success=True, ')
    # The bound in the message is the node's real limit: just below is taken, above is not.
    below, above = round(0.98 * bound, 3), round(1.02 * bound, 3)
    ok, no = ros2_all(['param', 'set', node, 'control_node.lambda', repr(below)],
                      ['param', 'set', node, 'control_node.identify.lambda', repr(above)])
    assert (ok.popen.returncode, ok.stdout, ok.stderr) == (0, 'Set parameter successful\n', '')
    assert no.stderr.startswith(
        "Setting parameter failed: parameter 'control_node.identify.lambda': ")
    get_lambda, get_mode = ros2_all(['param', 'get', node, 'control_node.lambda'],
                                    ['param', 'get', node, 'control_node.mode'])
    assert math.isclose(float(get_lambda.stdout.split()[-1]), below)
    assert get_mode.stdout == 'String value is: identify\n'
