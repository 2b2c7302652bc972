"""The bridge's serial link: a reader thread around ``protocol.HostSession`` that opens the port,
handshakes, streams, sends commands and reconnects by itself. No rclpy.

::

    link = SerialLink(LinkConfig(port="/dev/ttyACM0"), listener=my_listener)
    link.start()                        # own thread; never blocks the caller
    link.command(25.0)                  # -> CommandResult(sent=True, reason=None)
    link.diagnostics()                  # link health as a flat dict (for /diagnostics)
    link.stop()                         # sends 0 % first if a session is up, then closes

States (``LinkState``)::

    DISCONNECTED --port opens--> CONNECTING --device HELLO reply--> LINKED
         ^                          |  ^                              |
         +------- read/write error, device gone (every state) --------+
                                    +--- no SENSOR for stale_timeout, or the device
                                         announces itself again (it restarted) ---+
    CONNECTING/LINKED --version or counts-per-rev mismatch--> ERROR (port kept, motor 0)

Safety rules implemented here (docs/protocol.md s. 5, 9):

* SENSOR frames reach the listener only inside a session (after the device's HELLO reply), so
  nothing buffered from before, and nothing at all while disconnected, is ever passed on.
* A command is sent only inside the session it was given in: commands given while disconnected
  or before the new session are dropped (counted), never replayed; the device itself starts every
  session at 0 %.
* NaN, infinite and out-of-range duties are refused here (``protocol.validate_duty``), counted by
  reason, and a 0 % command is sent in their place: they never reach the wire.
* ``stop()`` sends 0 % before closing the port.

The listener's methods are called from the link thread, in the order the frames arrived, outside
the link's lock (a listener may call ``diagnostics()`` or ``command()``).
"""
from __future__ import annotations

import math
import os
import select
import threading
import time
from dataclasses import dataclass
from enum import Enum
from typing import Any, Callable, Dict, List, NamedTuple, Optional, Tuple

from .protocol import (DEFAULT_BAUD, CommandRejected, DecoderStats, Fault, FaultCode, Hello,
                       HostSession, Nack, Role, SensorFlag, SensorFrame, Verdict, validate_duty)

__all__ = ["LinkState", "LinkConfig", "LinkConfigError", "LinkListener", "CommandResult",
           "SerialLink", "health", "FORBIDDEN_BAUD"]

#: Opening the Due's ports at 1200 baud erases its flash (docs/protocol.md s. 1).
FORBIDDEN_BAUD = 1200


class LinkState(str, Enum):
    STOPPED = "stopped"              # not started, or stopped
    DISCONNECTED = "disconnected"    # port not open (device absent): retrying
    CONNECTING = "connecting"        # port open, HELLO sent, waiting for the device's reply
    LINKED = "linked"                # session up: SENSOR frames stream, commands go out
    ERROR = "error"                  # device refused or misconfigured: no session, motor at 0


class LinkConfigError(ValueError):
    def __init__(self, name: str, message: str):
        super().__init__(f"{name}: {message}")
        self.name = name


def _positive(name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise LinkConfigError(name, f"must be a positive number of seconds, got {v!r}")
    return float(v)


@dataclass(frozen=True)
class LinkConfig:
    port: str                                 # device path, e.g. /dev/ttyACM0 or a symlink
    baud: int = DEFAULT_BAUD                  # 250000 (programming port); native USB ignores it
    exclusive: bool = True                    # advisory lock: a second opener fails clearly
    reconnect_period_s: float = 0.2           # retry opening the port this often
    stale_timeout_s: float = 0.25             # linked, no SENSOR frame this long: handshake again
    write_timeout_s: float = 0.05             # a write blocked this long counts as a lost link
    expected_counts_per_rev: Optional[int] = None   # refuse a device reporting another value
    host_name: str = "iajr-hst"

    def __post_init__(self):
        if not isinstance(self.port, str) or not self.port.strip():
            raise LinkConfigError("port", f"must name the serial device, got {self.port!r}")
        if isinstance(self.baud, bool) or not isinstance(self.baud, int) or self.baud <= 0:
            raise LinkConfigError("baud", f"must be a positive integer, got {self.baud!r}")
        if self.baud == FORBIDDEN_BAUD:
            raise LinkConfigError("baud", "1200 baud makes the Arduino Due erase its flash; use "
                                          f"{DEFAULT_BAUD} (docs/protocol.md section 1)")
        for name in ("reconnect_period_s", "stale_timeout_s", "write_timeout_s"):
            _positive(name, getattr(self, name))
        cpr = self.expected_counts_per_rev
        if cpr is not None and (isinstance(cpr, bool) or not isinstance(cpr, int)
                                or not 0 < cpr < 65536):
            raise LinkConfigError("expected_counts_per_rev", f"must be 1..65535, got {cpr!r}")


class LinkListener:
    """What the link reports (all no-ops here; the bridge node overrides them)."""

    def on_session(self, hello: Hello, session: int) -> None:
        """A session started: SENSOR frames follow. ``session`` counts from 1."""

    def on_sensor(self, frame: SensorFrame, device_time_us: int, seq: int, rx_ns: int) -> None:
        """A SENSOR frame of the current session; ``device_time_us`` is its unwrapped device
        time, ``rx_ns`` the link clock when its bytes were read."""

    def on_link_lost(self, reason: str) -> None:
        """The session ended: no SENSOR frames until the next ``on_session``."""

    def on_fault(self, fault: Fault) -> None:
        """A FAULT report from the device."""

    def on_nack(self, nack: Nack) -> None:
        """The device refused one of our frames."""


class CommandResult(NamedTuple):
    sent: bool               # the duty was queued for the current session
    reason: Optional[str]    # why not: not_linked | non_finite | out_of_range | not_a_number


class _PythonLogger:
    def __init__(self):
        import logging
        self._log = logging.getLogger("iajr_hw_bridge.link")

    def __getattr__(self, name):
        return getattr(self._log, name)


_STAT_FIELDS = ("bytes_in", "frames_good", "frames_bad", "seq_drops", "seq_reorders")


class SerialLink:
    """The serial link to the Due (or the emulated Due) in its own thread. Thread-safe API."""

    def __init__(self, config: LinkConfig, listener: Optional[LinkListener] = None,
                 logger=None, serial_factory: Optional[Callable[..., Any]] = None,
                 clock_ns: Callable[[], int] = time.monotonic_ns):
        self.config = config
        self.listener = listener or LinkListener()
        self.log = logger or _PythonLogger()
        if serial_factory is None:
            import serial
            serial_factory = serial.Serial
        self._factory = serial_factory
        self._clock_ns = clock_ns
        self._lock = threading.RLock()
        self._changed = threading.Condition(self._lock)
        self._session = HostSession(name=config.host_name,
                                    expected_counts_per_rev=config.expected_counts_per_rev)
        self._port = None
        self._thread: Optional[threading.Thread] = None
        self._stop_evt = threading.Event()
        self._zero_on_stop = True
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self._state = LinkState.STOPPED
        self._state_since_ns = clock_ns()
        self._session_id = 0                  # increments per session: commands carry it
        self._pending: Optional[Tuple[int, float]] = None
        self._next_open_ns = 0
        self._open_error_logged = False
        self._connect_warned = False
        self._error: Optional[str] = None
        self._last_error: Optional[str] = None
        # statistics over all connections (the decoder of the current one is added on read)
        self._totals = DecoderStats()
        self.counters: Dict[str, int] = {k: 0 for k in (
            "connects", "disconnects", "sessions", "stalls", "device_restarts",
            "commands_sent", "commands_superseded", "commands_dropped_not_linked",
            "commands_refused", "refused_non_finite", "refused_out_of_range",
            "refused_not_a_number", "nacks", "faults")}
        self._last_rx_ns: Optional[int] = None
        self._last_sensor_ns: Optional[int] = None
        self._last_sensor: Optional[SensorFrame] = None
        self._last_command: Optional[float] = None
        #: the last duty given to command() was refused (a 0 % went out in its place)
        self.last_command_refused = False
        self._faults: Dict[int, Fault] = {}
        self._nack_reasons: Dict[str, int] = {}
        self._device_hello: Optional[Hello] = None
        self._events: List[Tuple[str, tuple]] = []   # for the listener, in order (under lock)

    # ------------------------------------------------------------------ life cycle
    def start(self) -> None:
        with self._lock:
            if self._thread is not None:
                raise RuntimeError("SerialLink already started")
            self._set_state(LinkState.DISCONNECTED)
            self._thread = threading.Thread(target=self._run, name="iajr-serial-link",
                                            daemon=True)
        self._thread.start()

    def stop(self, send_zero: bool = True, timeout: float = 2.0) -> None:
        """Stop the thread; with ``send_zero`` a live session gets a 0 % command first."""
        self._zero_on_stop = send_zero
        self._stop_evt.set()
        self._wake()
        t = self._thread
        if t is not None and t is not threading.current_thread():
            t.join(timeout)
            if t.is_alive():
                self.log.error("serial link thread did not stop within %.1f s" % timeout)
                return
        with self._lock:
            fds = (self._wake_r, self._wake_w)
            self._wake_r = self._wake_w = -1
        for fd in fds:
            if fd >= 0:
                try:
                    os.close(fd)
                except OSError:
                    pass

    @property
    def state(self) -> LinkState:
        return self._state

    @property
    def device_hello(self) -> Optional[Hello]:
        return self._device_hello

    def wait_for(self, predicate: Callable[["SerialLink"], bool], timeout: float) -> bool:
        """Block until ``predicate(link)`` holds (checked on every state change and frame)."""
        deadline = time.monotonic() + timeout
        with self._changed:
            while not predicate(self):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._changed.wait(min(left, 0.05))
            return True

    # ------------------------------------------------------------------ commands
    def command(self, duty) -> CommandResult:
        """Queue a PWM duty [%] for the current session (the newest one wins).

        Refused duties (NaN, inf, beyond +/-100 %, not a number) are counted by reason and a 0 %
        command is queued in their place; nothing is queued outside a session.
        """
        reason = None
        try:
            d = validate_duty(duty)
        except CommandRejected as exc:
            reason = exc.reason
            d = 0.0
        with self._lock:
            if reason is not None:
                self.counters["commands_refused"] += 1
                self.counters["refused_" + reason] += 1
            self.last_command_refused = reason is not None
            if self._state is not LinkState.LINKED:
                self.counters["commands_dropped_not_linked"] += 1
                return CommandResult(False, reason or "not_linked")
            if self._pending is not None:
                self.counters["commands_superseded"] += 1
            self._pending = (self._session_id, d)
        self._wake()
        return CommandResult(reason is None, reason)

    # ------------------------------------------------------------------ thread
    def _wake(self) -> None:
        with self._lock:
            if self._wake_w < 0:
                return
            try:
                os.write(self._wake_w, b"x")
            except OSError:       # full (a wake is pending anyway) or closed
                pass

    def _now_ns(self) -> int:
        return self._clock_ns()

    def _set_state(self, state: LinkState) -> None:
        if state is not self._state:
            self._state = state
            self._state_since_ns = self._now_ns()
            self._changed.notify_all()

    def _run(self) -> None:
        try:
            while not self._stop_evt.is_set():
                if self._port is None:
                    now = self._now_ns()
                    if now >= self._next_open_ns:
                        self._try_open(now)
                    if self._port is None:
                        wait = max(0.0, (self._next_open_ns - self._now_ns()) / 1e9)
                        self._select([], min(wait, 0.1))
                        continue
                self._serve_once()
        except Exception as exc:  # noqa: BLE001 - never die silently: report and leave safe
            self.log.error(f"serial link thread failed: {exc!r}")
            with self._lock:
                self._error = f"link thread failed: {exc!r}"
                self._set_state(LinkState.ERROR)
        finally:
            self._shutdown_port()

    def _select(self, fds: List[int], timeout: float) -> List[int]:
        try:
            r, _, _ = select.select(fds + [self._wake_r], [], [], timeout)
        except (OSError, ValueError):
            return []
        if self._wake_r in r:
            try:
                while os.read(self._wake_r, 4096):
                    pass
            except (BlockingIOError, OSError):
                pass
        return r

    def _try_open(self, now: int) -> None:
        cfg = self.config
        try:
            port = self._factory(port=cfg.port, baudrate=cfg.baud, timeout=0,
                                 write_timeout=cfg.write_timeout_s, exclusive=cfg.exclusive)
            port.reset_input_buffer()
        except Exception as exc:  # noqa: BLE001 - SerialException, OSError, ValueError ...
            self._next_open_ns = now + int(cfg.reconnect_period_s * 1e9)
            with self._lock:
                self._last_error = f"cannot open {cfg.port}: {exc}"
            if not self._open_error_logged:
                self._open_error_logged = True
                self.log.warning(f"cannot open {cfg.port}: {exc}; retrying every "
                                 f"{cfg.reconnect_period_s:g} s")
            return
        self._open_error_logged = False
        self._connect_warned = False
        self.log.info(f"opened {cfg.port} at {cfg.baud} baud; waiting for the device's HELLO")
        try:
            with self._lock:
                self._port = port
                self.counters["connects"] += 1
                self._restart_session(now)
        except Exception as exc:  # noqa: BLE001 - the device vanished right away
            self._lost(f"{type(exc).__name__}: {exc}")

    def _restart_session(self, now: int) -> None:
        """New HostSession state (new decoder): fold the old statistics, send HELLO."""
        s = self._session.decoder.stats
        for f in _STAT_FIELDS:
            setattr(self._totals, f, getattr(self._totals, f) + getattr(s, f))
        for v, n in s.by_verdict.items():
            self._totals.by_verdict[v] += n
        hello = self._session.start(now // 1000)
        self._error = None
        self._set_state(LinkState.CONNECTING)
        self._write(hello)

    def _write(self, data: bytes) -> None:
        if data and self._port is not None:
            self._port.write(data)

    def _serve_once(self) -> None:
        port = self._port
        try:
            r = self._select([port.fileno()], 0.01)
            data = b""
            rx_ns = self._now_ns()
            if port.fileno() in r:
                data = port.read(port.in_waiting or 1)
                if not data:
                    raise OSError("device reports readiness to read but returned no data")
            self._receive(data, rx_ns)
            self._dispatch()
            self._send_and_poll(self._now_ns())
            self._dispatch()
        except Exception as exc:  # noqa: BLE001 - SerialException/OSError/termios.error: gone
            self._lost(f"{type(exc).__name__}: {exc}")

    def _receive(self, data: bytes, rx_ns: int) -> None:
        if not data:
            return
        with self._lock:
            events = self._events
            frames, reply = self._session.receive(data, rx_ns // 1000)
            self._write(reply)
            for f in frames:
                self._last_rx_ns = rx_ns
                m = f.message
                if isinstance(m, SensorFrame):
                    if self._state is LinkState.LINKED:
                        self._last_sensor_ns = rx_ns
                        self._last_sensor = m
                        t_dev = self._session.device_time.update(m.t_us)
                        events.append(("sensor", (m, t_dev, f.seq, rx_ns)))
                elif isinstance(m, Hello):
                    if m.role != Role.DEVICE or m.is_refused:
                        continue
                    if m.is_reply:
                        self._begin_session(m, rx_ns)
                    elif self._state is LinkState.LINKED:
                        # the device waits for a host again: it restarted or timed us out
                        self.counters["device_restarts"] += 1
                        self._end_session(
                            f"the device announced itself again (reset cause: "
                            f"{m.reset_cause_name}): it restarted or dropped the session",
                            LinkState.CONNECTING)
                elif isinstance(m, Fault):
                    self.counters["faults"] += 1
                    self._faults[m.code] = m
                    events.append(("fault", (m,)))
                elif isinstance(m, Nack):
                    self.counters["nacks"] += 1
                    name = m.reason_name
                    self._nack_reasons[name] = self._nack_reasons.get(name, 0) + 1
                    events.append(("nack", (m,)))
            if self._session.error is not None and self._state is not LinkState.ERROR:
                msg = str(self._session.error)
                self._end_session(msg, LinkState.ERROR)
                self._error = msg
                self.log.error(msg)
            if frames:
                self._changed.notify_all()

    def _begin_session(self, hello: Hello, now: int) -> None:
        self._device_hello = hello
        cpr = self.config.expected_counts_per_rev
        if cpr is not None and hello.counts_per_rev != cpr:
            msg = (f"the device '{hello.name}' reports {hello.counts_per_rev} encoder counts per "
                   f"revolution, the robot configuration says {cpr} "
                   f"(sensors.encoder.counts_per_rev): fix one of them; no data is published "
                   f"and the motor stays at 0 % until they agree")
            self._end_session(msg, LinkState.ERROR)
            if self._error != msg:
                self.log.error(msg)
            self._error = msg
            return
        if self._state is LinkState.LINKED:      # a second reply: a new session all the same
            self._end_session("new session", LinkState.CONNECTING)
        self._session_id += 1
        self.counters["sessions"] += 1
        self._pending = None
        self._last_sensor_ns = now               # the stale timer starts with the session
        self._error = None
        self.last_command_refused = False
        self._set_state(LinkState.LINKED)
        self.log.info(f"linked to '{hello.name}' firmware {hello.fw_version_str} on "
                      f"{self.config.port} (session {self.counters['sessions']}, device reset "
                      f"cause: {hello.reset_cause_name})")
        if hello.reset_cause == 2:
            self.log.warning("the device's last reset was its hardware watchdog: the firmware "
                             "hung before")
        self._events.append(("session", (hello, self.counters["sessions"])))

    def _end_session(self, reason: str, state: LinkState) -> None:
        if self._state is LinkState.LINKED:
            self._events.append(("lost", (reason,)))
        self._pending = None
        self._last_error = reason
        self._set_state(state)

    def _send_and_poll(self, now: int) -> None:
        cfg = self.config
        with self._lock:
            p, self._pending = self._pending, None
            if p is not None and p[0] == self._session_id and self._state is LinkState.LINKED:
                self._write(self._session.command(p[1]))
                self.counters["commands_sent"] += 1
                self._last_command = p[1]
            self._write(self._session.poll(now // 1000))
            if (self._state is LinkState.LINKED and self._last_sensor_ns is not None
                    and now - self._last_sensor_ns > cfg.stale_timeout_s * 1e9):
                age = (now - self._last_sensor_ns) / 1e6
                self.counters["stalls"] += 1
                reason = (f"no SENSOR frame from the device for {age:.0f} ms; handshaking again")
                self.log.warning(reason)
                self._end_session(reason, LinkState.CONNECTING)
                self._restart_session(now)
            if (self._state is LinkState.CONNECTING and not self._connect_warned
                    and now - self._state_since_ns > 2e9):
                self._connect_warned = True
                self.log.warning(f"no HELLO reply from the device on {cfg.port} for 2 s: is it "
                                 f"running the iajr firmware, on the programming port at "
                                 f"{cfg.baud} baud? (still trying)")

    def _lost(self, reason: str) -> None:
        cfg = self.config
        with self._lock:
            port, self._port = self._port, None
            self._end_session(f"device gone: {reason}", LinkState.DISCONNECTED)
            self.counters["disconnects"] += 1
            self._next_open_ns = self._now_ns() + int(cfg.reconnect_period_s * 1e9)
        self.log.warning(f"serial link on {cfg.port} lost ({reason}); reconnecting every "
                         f"{cfg.reconnect_period_s:g} s")
        self._close(port)
        self._dispatch()

    @staticmethod
    def _close(port) -> None:
        if port is not None:
            try:
                port.close()
            except Exception:  # noqa: BLE001 - closing a vanished device may fail
                pass

    def _shutdown_port(self) -> None:
        with self._lock:
            port, self._port = self._port, None
            if port is not None and self._state is LinkState.LINKED and self._zero_on_stop:
                try:
                    port.write(self._session.command(0.0))
                    port.flush()
                    self.counters["commands_sent"] += 1
                    self._last_command = 0.0
                    self.log.info("sent 0 % to the device before closing the port")
                except Exception as exc:  # noqa: BLE001
                    self.log.warning(f"could not send 0 % before closing: {exc}")
            self._end_session("link stopped", LinkState.STOPPED)
        self._close(port)
        self._dispatch()

    def _dispatch(self) -> None:
        with self._lock:
            events, self._events = self._events, []
        li = self.listener
        for kind, args in events:
            try:
                if kind == "sensor":
                    li.on_sensor(*args)
                elif kind == "session":
                    li.on_session(*args)
                elif kind == "lost":
                    li.on_link_lost(*args)
                elif kind == "fault":
                    li.on_fault(*args)
                elif kind == "nack":
                    li.on_nack(*args)
            except Exception as exc:  # noqa: BLE001 - a listener bug must not kill the link
                self.log.error(f"link listener failed on {kind}: {exc!r}")

    # ------------------------------------------------------------------ diagnostics
    def diagnostics(self) -> Dict[str, Any]:
        """Link health as plain values (cumulative over reconnections where it says so)."""
        now = self._now_ns()
        with self._lock:
            s = self._session.decoder.stats
            t = self._totals
            d: Dict[str, Any] = {"link_state": self._state.value, "port": self.config.port,
                                 "baud": self.config.baud,
                                 "state_age_s": (now - self._state_since_ns) / 1e9}
            for f in _STAT_FIELDS:
                d[f] = getattr(t, f) + getattr(s, f)
            for v in Verdict:
                if v is not Verdict.OK:
                    d[f"bad_{v.value}"] = t.by_verdict[v] + s.by_verdict[v]
            d["last_seen_age_s"] = (None if self._last_rx_ns is None
                                    else (now - self._last_rx_ns) / 1e9)
            d["last_sensor_age_s"] = (None if self._last_sensor_ns is None
                                      else (now - self._last_sensor_ns) / 1e9)
            d["rtt_ms"] = (None if self._session.rtt_us is None or not self._session.linked
                           else self._session.rtt_us / 1000.0)
            d.update(self.counters)
            d.update({f"nack_{k}": n for k, n in sorted(self._nack_reasons.items())})
            d["last_command_percent"] = self._last_command
            h = self._device_hello
            if h is not None:
                d.update({"device": h.name, "firmware": h.fw_version_str,
                          "device_reset_cause": h.reset_cause_name,
                          "counts_per_rev": h.counts_per_rev})
            m = self._last_sensor
            if m is not None and self._state is LinkState.LINKED:
                d["battery_v"] = m.battery_mv / 1000.0
                d["device_duty_percent"] = m.duty_percent
                d["device_flags"] = "|".join(f.name for f in SensorFlag if m.flags & f) or "-"
                active = [f.name for f in (SensorFlag.LOW_BATTERY, SensorFlag.DRIVER_FAULT,
                                           SensorFlag.WATCHDOG_TRIPPED, SensorFlag.RC_LOST)
                          if m.flags & f]
                d["device_faults_active"] = ",".join(active) or "none"
            for code, f in sorted(self._faults.items()):
                d[f"fault_{f.code_name}"] = f.describe()
            if self._error is not None:
                d["error"] = self._error
            if self._last_error is not None:
                d["last_error"] = self._last_error
            return d

    @property
    def hardware_id(self) -> str:
        h = self._device_hello
        if h is None:
            return f"iajr-due@{self.config.port}"
        return f"{h.name} fw {h.fw_version_str} @ {self.config.port}"


def health(d: Dict[str, Any], previous: Optional[Dict[str, Any]] = None) -> Tuple[int, str]:
    """``(level, message)`` for a ``diagnostics()`` dict: 0 OK, 1 WARN, 2 ERROR.

    ``previous`` (the last report) turns growing error counters into a warning."""
    state = d.get("link_state")
    port = d.get("port")
    if state == LinkState.ERROR.value:
        return 2, d.get("error", "link error")
    if state == LinkState.DISCONNECTED.value:
        return 2, f"device not connected on {port} (reconnecting): {d.get('last_error', '')}"
    if state == LinkState.STOPPED.value:
        return 2, "link stopped"
    if state == LinkState.CONNECTING.value:
        return 1, f"port {port} open, waiting for the device's HELLO reply"
    faults = d.get("device_faults_active", "none")
    latched = [f for f in ("LOW_BATTERY", "DRIVER_FAULT") if f in faults]
    if latched:
        return 2, f"device fault latched: {', '.join(latched)}; motor held at 0 %"
    warn = []
    if previous is not None:
        for key, what in (("frames_bad", "bad frames"), ("seq_drops", "dropped frames")):
            n = d.get(key, 0) - previous.get(key, 0)
            if n > 0:
                warn.append(f"{n} {what}")
    age = d.get("last_sensor_age_s")
    if age is not None and age > 0.05:
        warn.append(f"last sensor frame {age * 1000:.0f} ms ago")
    if "RC_LOST" in faults:
        warn.append("RC signal lost")
    name = d.get("device", "device")
    if warn:
        return 1, f"linked to {name}: " + ", ".join(warn)
    return 0, f"linked to {name} {d.get('firmware', '')}, streaming"
