"""Helpers of the bridge / emulated-Due tests (a uniquely named module, imported by the tests).

Fixtures: ``make_due`` (an EmulatedDue on a real pty with a link symlink in tmp_path, stopped at
the end of the test), ``make_link`` (a SerialLink with a recording listener, stopped at the end).
"""
import threading
import time

import pytest

from hw_bridge_paths import REPO

from iajr_hw_bridge import protocol as p
from iajr_hw_bridge.emulated_due import EmulatedDue
from iajr_hw_bridge.link import LinkConfig, LinkListener, SerialLink
from iajr_sim.params import load_config

CONFIG = REPO / "config" / "basketball.yaml"


def basketball():
    return load_config(CONFIG)


def wait_until(pred, timeout, period=0.002):
    """Poll ``pred`` until it holds; returns its last value (a condition, not a fixed sleep)."""
    deadline = time.monotonic() + timeout
    while True:
        v = pred()
        if v or time.monotonic() > deadline:
            return v
        time.sleep(period)


def host_frames(data: bytes):
    """Every frame the host put on the wire (decoded as the device would)."""
    return p.FrameDecoder().feed(bytes(data))


def host_duties(data: bytes):
    return [f.message.duty_percent for f in host_frames(data)
            if isinstance(f.message, p.PwmCommand)]


class Recorder(LinkListener):
    """Records the link's events in order, with the monotonic time they came."""

    def __init__(self):
        self.events = []          # (kind, t, payload)
        self.cond = threading.Condition()

    def _add(self, kind, payload):
        with self.cond:
            self.events.append((kind, time.monotonic(), payload))
            self.cond.notify_all()

    def on_session(self, hello, session):
        self._add("session", (hello, session))

    def on_sensor(self, frame, device_time_us, seq, rx_ns):
        self._add("sensor", (frame, device_time_us, seq))

    def on_link_lost(self, reason):
        self._add("lost", reason)

    def on_fault(self, fault):
        self._add("fault", fault)

    def on_nack(self, nack):
        self._add("nack", nack)

    def of(self, kind):
        with self.cond:
            return [e for e in self.events if e[0] == kind]

    def sensors(self):
        return [e[2][0] for e in self.of("sensor")]

    def wait(self, pred, timeout):
        deadline = time.monotonic() + timeout
        with self.cond:
            while not pred(self):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self.cond.wait(left)
            return True

    def count(self, kind):
        with self.cond:
            return sum(1 for e in self.events if e[0] == kind)


@pytest.fixture
def make_due(tmp_path, firmware_lib):
    dues = []

    def make(cfg=None, **kw):
        kw.setdefault("link", str(tmp_path / f"due{len(dues)}"))
        due = EmulatedDue(cfg or basketball(), **kw)
        dues.append(due)
        due.start()
        return due

    yield make
    for d in dues:
        alive = d._thread is not None and d._thread.is_alive()
        d.stop()
        assert d.error is None and alive, f"the emulator's loop died: {d.error!r}"


@pytest.fixture
def make_link():
    links = []

    def make(port, **kw):
        kw.setdefault("expected_counts_per_rev", 4096)
        rec = Recorder()
        link = SerialLink(LinkConfig(port=port, **kw), listener=rec)
        links.append(link)
        link.start()
        return link, rec

    yield make
    for link in links:
        link.stop()
