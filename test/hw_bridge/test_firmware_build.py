"""Builds and runs the firmware core's C++ host tests (g++, with ASan/UBSan) and checks the
Cortex-M3 build (or its clear skip message when arm-none-eabi-g++ is absent)."""
import re
import shutil
import subprocess

import pytest

from hw_bridge_paths import REPO

FW = REPO / "firmware"


def make(*args, **env):
    import os
    e = dict(os.environ)
    e.update(env)
    return subprocess.run(["make", "-C", str(FW), *args], capture_output=True, text=True,
                          timeout=600, env=e)


def test_cpp_host_tests_pass():
    r = make("test")
    out = r.stdout + r.stderr
    m = re.search(r"^(\d+) passed, (\d+) failed$", r.stdout, re.M)
    assert m, out[-3000:]
    passed, failed = int(m.group(1)), int(m.group(2))
    assert r.returncode == 0 and failed == 0, out[-3000:]
    assert passed >= 40
    # the shared vectors were really read (the vector tests are among those run)
    for name in ("crc_vectors", "cobs_vectors", "frame_vectors_decode", "frame_vectors_encode",
                 "invalid_vectors_give_expected_verdict", "pwm_command_vectors"):
        assert f"PASS {name}" in r.stdout


@pytest.mark.skipif(shutil.which("arm-none-eabi-g++") is None,
                    reason="gcc-arm-none-eabi not installed (scripts/setup installs it)")
def test_cortex_m3_build_fits_and_needs_no_heap():
    r = make("arm")
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    m = re.search(r"^\s*(\d+)\s+(\d+)\s+(\d+)\s+\d+\s+\w+\s+\(TOTALS\)", r.stdout, re.M)
    assert m, r.stdout
    text, data, bss = map(int, m.groups())
    assert 1000 < text < 16 * 1024  # the Due has 512 KB of flash; the core should stay small
    assert data == 0 and bss == 0   # all state lives in the Firmware object the sketch owns
    assert "no malloc, operator new or exception support" in r.stdout


def test_arm_target_is_skipped_with_a_clear_message_without_the_toolchain():
    r = make("arm", ARM_CXX="arm-none-eabi-g++-does-not-exist")
    assert r.returncode == 0
    assert "SKIPPED" in r.stdout and "gcc-arm-none-eabi" in r.stdout


def _c_defines(path):
    text = path.read_text()
    return {m.group(1): m.group(2) for m in re.finditer(r"^#define (\w+) (\S+)", text, re.M)}


def _c_enums(path):
    """name -> value of every `kName = value,` enumerator in a header."""
    text = path.read_text()
    return {m.group(1): int(m.group(2), 0)
            for m in re.finditer(r"\b(k\w+) = (0x[0-9A-Fa-f]+|\d+)\b", text)}


def test_python_and_cpp_agree_on_every_code():
    from iajr_hw_bridge import protocol as p
    enums = _c_enums(FW / "core" / "iajr_protocol.h")

    def camel(name):
        return "".join(w.capitalize() for w in name.lower().split("_"))

    checks = 0
    for prefix, py in (("kMsg", p.MsgType), ("kFault", p.FaultCode), ("kNack", p.NackReason)):
        for member in py:
            assert enums[prefix + camel(member.name)] == member.value, member
            checks += 1
    for member in p.SensorFlag:
        assert enums["kSensor" + camel(member.name)] == member.value, member
        checks += 1
    assert enums["kHelloReply"] == p.HelloFlag.REPLY and enums["kHelloRefused"] == p.HelloFlag.REFUSED
    assert enums["kFaultStopsMotor"] == p.FaultFlag.STOPS_MOTOR
    assert enums["kFaultCodeCount"] == max(p.FaultCode) + 1
    assert checks > 25


def test_sketch_pin_map_matches_the_protocol(firmware_lib):
    from iajr_hw_bridge import protocol as p
    from iajr_hw_bridge.firmware_core import FirmwareCore
    d = _c_defines(FW / "iajr_due" / "pin_map.h")
    assert int(d["IAJR_SERIAL_BAUD"].rstrip("UL")) == p.DEFAULT_BAUD
    cfg = FirmwareCore.default_config()
    assert 4 * int(d["IAJR_ENCODER_LINES"]) == cfg["counts_per_rev"]
    assert cfg["sensor_period_us"] == p.SENSOR_PERIOD_US
    assert cfg["cmd_timeout_us"] == p.CMD_TIMEOUT_US
    assert cfg["link_timeout_us"] == p.LINK_TIMEOUT_US
    assert cfg["hello_period_us"] == p.HELLO_PERIOD_US
    assert int(d["IAJR_LOW_BATTERY_MV"]) == cfg["low_battery_mv"]
