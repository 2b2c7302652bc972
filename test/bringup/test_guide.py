"""docs/bringup.md stays true: every command is run by a test, the wiring table is the
firmware's pin map, the flashing commands are firmware/README.md's, the numbers in the prose
are the tools' defaults. ROS-free (reads files only)."""
import ast
import re

import pytest

import bringup_helpers as bh

TEST_DIR = bh.REPO / 'test' / 'bringup'
PIN_MAP = bh.REPO / 'firmware' / 'iajr_due' / 'pin_map.h'
FW_README = bh.REPO / 'firmware' / 'README.md'


def _g_calls():
    """The string arguments of every ``G('...')`` call in the bring-up tests."""
    found = set()
    for path in TEST_DIR.glob('test_*.py'):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and getattr(node.func, 'id', None) == 'G' \
                    and node.args and isinstance(node.args[0], ast.Constant):
                found.add(node.args[0].value)
    return found


def test_the_guide_has_commands():
    cmds = bh.guide_commands()
    assert len(cmds) >= 15
    assert any(c.startswith('ros2 run iajr_bringup calibrate_ir') for c in cmds)
    assert any(c.startswith('ros2 run iajr_bringup bench_identify') for c in cmds)
    assert any(c.startswith('ros2 run iajr_bringup recorder') for c in cmds)
    assert any(c.startswith('ros2 run iajr_bringup plot_run') for c in cmds)


def test_every_command_of_the_guide_is_run_by_a_test():
    run = _g_calls()
    missing = [c for c in bh.guide_commands() if c not in run]
    assert not missing, f'guide commands no test runs through G(): {missing}'


def test_the_guide_uses_only_its_own_variables():
    allowed = {'IAJR_ROBOT', 'IAJR_PORT', 'IAJR_DUE_PID', 'PWD'}
    for block in bh.guide_blocks():
        for line in block:
            for var in re.findall(r'\$\{?([A-Za-z_][A-Za-z0-9_]*)', line):
                assert var in allowed, line
            if line.startswith('export '):
                assert line.split()[1].split('=')[0] in bh.GUIDE_VARIABLES, line


def _pins():
    pins = {}
    for m in re.finditer(r'^#define (IAJR_\w+) (\S+)', PIN_MAP.read_text(), re.M):
        pins[m.group(1)] = m.group(2)
    return pins


def _wiring_table():
    rows = {}
    text = bh.GUIDE.read_text()
    section = text[text.index('## 1. Wiring'):text.index('## 2. Flashing')]
    for line in section.splitlines():
        if line.startswith('|') and not line.startswith('|---'):
            cells = [c.strip() for c in line.strip('|').split('|')]
            rows[cells[0]] = cells
    return rows


@pytest.mark.parametrize('row, macro', [
    ('encoder A', 'IAJR_PIN_ENC_A'), ('encoder B', 'IAJR_PIN_ENC_B'),
    ('encoder index Z', 'IAJR_PIN_ENC_INDEX'), ('IR range finder output', 'IAJR_PIN_IR'),
    ('battery divider', 'IAJR_PIN_BATTERY'), ('spring contact switch S_c', 'IAJR_PIN_CONTACT'),
    ('motor driver PWM', 'IAJR_PIN_MOTOR_PWM'), ('motor driver DIR', 'IAJR_PIN_MOTOR_DIR'),
    ('motor driver SLP', 'IAJR_PIN_MOTOR_SLP'), ('motor driver FLT', 'IAJR_PIN_MOTOR_FLT'),
])
def test_wiring_table_matches_the_pin_map(row, macro):
    cells = _wiring_table()[row]
    pin = cells[2].split()[0]                       # 'D2', 'A6 (D60)' -> 'A6', 'A0'
    want = _pins()[macro]
    assert pin == (want if want.startswith('A') else f'D{want}'), (row, pin, want)


def test_rc_and_electrical_values_match_the_pin_map():
    pins = _pins()
    rc = _wiring_table()['RC receiver CH1..CH6'][2]
    first, last = (int(x) for x in re.match(r'D(\d+)\.\.D(\d+)', rc).groups())
    assert [str(p) for p in range(first, last + 1)] == \
        [pins[f'IAJR_PIN_RC_CH{i}'] for i in range(1, 7)]
    table = _wiring_table()
    assert '250000 baud' in table['serial to the computer'][3]
    assert pins['IAJR_SERIAL_BAUD'] == '250000UL'
    assert f"{int(pins['IAJR_MOTOR_PWM_HZ'].rstrip('UL')) // 1000} kHz" in \
        table['motor driver PWM'][3]
    div = table['battery divider'][1]
    assert div == (f"{int(pins['IAJR_BATTERY_R_TOP_OHM'].rstrip('UL')) // 1000} kOhm / "
                   f"{int(pins['IAJR_BATTERY_R_BOTTOM_OHM'].rstrip('UL')) // 1000} kOhm")
    assert f"{int(pins['IAJR_LOW_BATTERY_MV']) / 1000:.1f} V" in table['battery divider'][3]
    assert pins['IAJR_CONTACT_ACTIVE_LOW'] == '1' and 'closed = LOW' in \
        table['spring contact switch S_c'][3]


def test_flashing_commands_are_the_firmware_readmes():
    (block,) = bh.guide_blocks('text')
    readme = FW_README.read_text()
    for cmd in block:
        if cmd.startswith('arduino-cli compile') or cmd.startswith('arduino-cli upload'):
            assert f'`{cmd}`' in readme, cmd
        for path in re.findall(r'firmware/[\w/.]+', cmd):
            assert (bh.REPO / path).exists(), path
    assert 'arduino-cli core install arduino:sam' in block
    assert (bh.REPO / 'firmware' / 'iajr_due' / 'iajr_due.ino').exists()
    assert (bh.REPO / 'firmware' / 'core' / 'library.properties').exists()


def test_numbers_in_the_prose_are_the_tools_defaults():
    from iajr_bringup import bench_identify, calibrate_ir, ir_calibration as ic
    from iajr_bringup.identification_run import THESIS_THRESHOLD
    text = ' '.join(bh.GUIDE.read_text().split())
    b = bench_identify._parser().parse_args([])
    assert f'more than {THESIS_THRESHOLD:g} in one 10 ms step' in text
    assert f'held for `--hold` ({b.hold:g} s)' in text
    assert f'`--timeout` ({b.timeout:g} s)' in text
    c = calibrate_ir._parser().parse_args(['--config', 'x'])
    assert f'for {c.duration:g} s (`--duration`)' in text
    assert f'more than {100 * ic.DEFAULT_MAX_NOISE:g} % spread' in text
    assert f'less than {100 * ic.DEFAULT_MIN_HEIGHT_CHANGE:g} cm apart' in text
    assert (f'{100 * ic.SENSOR_MIN_RANGE:g}-{100 * ic.SENSOR_MAX_RANGE:g} cm' in text)
    assert f'`{c.plot}`' in text
