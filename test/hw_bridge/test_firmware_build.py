"""Builds and runs the firmware core's C++ host tests (g++, with ASan/UBSan) and checks the
Cortex-M3 build (or its clear skip message when arm-none-eabi-g++ is absent)."""
import re
import shutil
import subprocess

import pytest

from conftest import REPO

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
