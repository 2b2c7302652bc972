"""Emulated Arduino Due: the simulated robot behind a real (pseudo-terminal) serial port.

The iajr_sim physics and sensor models (``SimulatedHardware`` in external-firmware mode) run in
real time; the firmware's own portable core, built for the host (``firmware_core.FirmwareCore``),
answers on the line exactly as the board would: protocol, handshake, command watchdog, duty
clamping and faults are the firmware's, not a Python copy. Every tick (1 ms by default):

1. bytes the host wrote are fed to the core;
2. the physics advances one tick with the duty the core drives (held);
3. the sensors are sampled as the Due's HAL reads them (raw quadrature counter and index latch,
   IR ADC, contact switch, battery, RC pulses) and set as the core's inputs;
4. the core runs its loop once at the new time (SENSOR frames at its own 10 ms schedule);
5. what the core sent goes out on the pty; its motor output becomes the duty for the next tick.

Unplugging (``unplug()``, SIGUSR1 on the command line) closes the emulator's end of the pty (the
host sees exactly what a USB unplug looks like: its read fails) and removes the link symlink; by
default the board loses power with the cable (the motor stops at once, the encoder counter is
lost). ``replug()`` (SIGUSR2) opens a new pty, points the symlink at it and boots a fresh core
(power-on reset; unreferenced encoder until its first index pulse). With
``unplug(power_off=False)`` only the data link goes: the core runs on (battery-powered board,
native USB port), its link timeout and watchdog take the motor to 0.

Command line::

    emulated_due --config config/basketball.yaml [--link /tmp/iajr_due] [--seed N]
                 [--rc 1500,1500,1000,1500,2000,1500] [--tick-ms 1.0] [--status-period 5]
                 [--ground-truth truth.csv]

prints ``emulated Due ready on /dev/pts/N`` (and the link), then a status line every few
seconds; Ctrl-C or SIGTERM exit cleanly (0). In-process (tests)::

    due = EmulatedDue(load_config("config/basketball.yaml"), link="/tmp/iajr_due")
    path = due.start(); ...; due.unplug(); due.replug(); due.stop()

Not a ROS node. The pty ignores the baud rate; the link's real capacity (25 kB/s at 250000
baud) is not throttled here (the traffic uses 17 % of it, docs/protocol.md s. 1).
"""
from __future__ import annotations

import argparse
import errno
import math
import os
import select
import signal
import sys
import threading
import time
import tty
from typing import Callable, Dict, List, Optional, Sequence

from iajr_sim.hardware import SimulatedHardware

from .firmware_core import FirmwareCore

__all__ = ["EmulatedDue", "main"]

RC_CHANNELS = 6


class EmulatedDue:
    """The robot ``cfg`` (an iajr_sim ``RobotConfig``) on an emulated Due behind a pty.

    ``link``: path of a symlink kept pointing at the current pty (stable across replugs).
    ``rc_us``: six pulse widths of a transmitter that is on (None: no receiver signal).
    ``firmware_config``: overrides of the core's settings (``FirmwareCore.default_config()``).
    ``tick_s``: emulator step (physics and firmware loop), 1 ms default.
    """

    def __init__(self, cfg, link: Optional[str] = None, *, tick_s: float = 0.001,
                 seed: Optional[int] = None, x0=None, rc_us: Optional[Sequence[int]] = None,
                 firmware_config: Optional[Dict[str, object]] = None,
                 record_host_bytes: bool = False, log: Optional[Callable[[str], None]] = None,
                 library: Optional[os.PathLike] = None):
        if not (math.isfinite(tick_s) and 1e-4 <= tick_s <= 0.01):
            raise ValueError(f"tick_s must be within 0.1..10 ms, got {tick_s!r}")
        self.cfg = cfg
        self.tick_us = int(round(tick_s * 1e6))
        self.link = link
        self.hw = SimulatedHardware(cfg, external_firmware=True, seed=seed, x0=x0)
        fw = {"counts_per_rev": int(cfg.sensors.encoder.counts_per_rev)}
        fw.update(firmware_config or {})
        self._fw_config = fw
        self._library = library
        self._rc = None if rc_us is None else self._check_rc(rc_us)
        self.log = log or (lambda msg: None)
        self.record_host_bytes = record_host_bytes
        self.host_bytes = bytearray()          # everything the host wrote (record_host_bytes)
        self._lock = threading.RLock()
        self._thread: Optional[threading.Thread] = None
        self._stop = threading.Event()
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self._master: Optional[int] = None
        self._slave: Optional[int] = None
        self.device_path: Optional[str] = None
        self.core: Optional[FirmwareCore] = None
        self.powered = False
        self._tx_pending = b""
        self._muted = False
        self._t_us = 0                          # emulated time since start [us]
        self._hooks: List[Callable[["EmulatedDue"], None]] = []
        self.error: Optional[BaseException] = None   # what ended the loop, if anything did
        self.stats = {"ticks": 0, "late_jumps": 0, "bytes_to_host": 0, "bytes_from_host": 0,
                      "bytes_lost_unplugged": 0, "bytes_lost_muted": 0, "unplugs": 0,
                      "replugs": 0, "boots": 0}
        self._boot(reset_cause=0)

    # ------------------------------------------------------------------ API
    @staticmethod
    def _check_rc(widths: Sequence[int]):
        w = [int(x) for x in widths]
        if len(w) != RC_CHANNELS or any(not 0 <= x <= 3000 for x in w):
            raise ValueError(f"RC needs {RC_CHANNELS} pulse widths in 0..3000 us, got {widths!r}")
        return w

    def start(self) -> str:
        """Open the pty, start the real-time loop; returns the device path."""
        with self._lock:
            if self._thread is not None:
                raise RuntimeError("EmulatedDue already started")
            self._open_pty()
            self._thread = threading.Thread(target=self._run, name="emulated-due", daemon=True)
        self._thread.start()
        return self.device_path

    def stop(self) -> None:
        self._stop.set()
        self._wake()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(5.0)
        with self._lock:
            self._close_pty()
            if self.core is not None:
                self.core.close()
                self.core = None
            self.powered = False
        for fd in (self._wake_r, self._wake_w):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.stop()

    @property
    def plugged(self) -> bool:
        return self._master is not None

    @property
    def port(self) -> Optional[str]:
        """What a host should open: the link symlink if there is one, else the pty."""
        return self.link or self.device_path

    @property
    def t(self) -> float:
        """[s] emulated time since start."""
        return self._t_us * 1e-6

    def unplug(self, power_off: bool = True) -> None:
        """Pull the cable: close the emulator's end of the pty (the host's reads fail) and remove
        the link. ``power_off``: the board was powered through it (motor stops at once)."""
        with self._lock:
            if not self.plugged:
                return
            self._close_pty()
            self._wake()
            self.stats["unplugs"] += 1
            if power_off and self.core is not None:
                self.core.close()
                self.core = None
                self.powered = False
                self.hw.drive(0.0)
            self.log(f"unplugged{' (board off)' if power_off else ''} at t={self.t:.3f} s")

    def replug(self) -> str:
        """Plug back in: new pty (the link follows); an unpowered board boots. Returns the path."""
        with self._lock:
            if self.plugged:
                return self.device_path
            if not self.powered:
                self._boot(reset_cause=0)
            self._open_pty()
            self.stats["replugs"] += 1
            self.log(f"plugged in on {self.device_path} at t={self.t:.3f} s")
        self._wake()
        return self.device_path

    def set_rc(self, widths_us: Optional[Sequence[int]]) -> None:
        """Transmitter on with these six pulse widths, or off (None: the receiver loses it)."""
        with self._lock:
            self._rc = None if widths_us is None else self._check_rc(widths_us)
            self._apply_rc()

    def set_driver_fault(self, fault: bool) -> None:
        with self._lock:
            if self.core is not None:
                self.core.set_driver_fault(fault)

    def set_muted(self, muted: bool) -> None:
        """Cut the board's TX line (as a hung firmware or a broken wire would): what the core
        sends is lost; the port stays open and the host's bytes still arrive."""
        with self._lock:
            self._muted = bool(muted)

    def inject_to_host(self, data: bytes) -> None:
        """Put raw bytes on the line towards the host (line noise, for tests)."""
        with self._lock:
            if self._master is not None:
                self._tx_pending += bytes(data)
        self._wake()

    def add_tick_hook(self, fn: Callable[["EmulatedDue"], None]) -> None:
        """``fn(emulator)`` after every tick, under the emulator's lock (tests record here)."""
        with self._lock:
            self._hooks.append(fn)

    def snapshot(self) -> Dict[str, object]:
        with self._lock:
            st = self.core.status() if self.core is not None else None
            return {"t": self.t, "plugged": self.plugged, "powered": self.powered,
                    "device_path": self.device_path,
                    "duty_percent": self.hw.applied_duty(),
                    "state": None if st is None else ("linked" if st.state else "waiting"),
                    "core": st, **self.stats}

    def ground_truth(self) -> Dict[str, object]:
        with self._lock:
            return self.hw.ground_truth()

    # ------------------------------------------------------------------ internals
    def _boot(self, reset_cause: int) -> None:
        """Power-on: a fresh firmware core (its clock starts at 0 like micros()), a fresh
        encoder counter (the quadrature decoder restarts at power-up)."""
        if self.core is not None:
            self.core.close()
        if self.stats["boots"]:
            self.hw.reset_encoder()
        self.core = FirmwareCore(self._fw_config, start_time_us=0, reset_cause=reset_cause,
                                 library=self._library)
        self.powered = True
        self.stats["boots"] += 1
        self._set_inputs()
        self._apply_rc()
        self.hw.drive(0.0)

    def _apply_rc(self) -> None:
        if self.core is None:
            return
        if self._rc is None:
            self.core.set_rc(None, transmitting=False)
        else:
            self.core.set_rc(self._rc, transmitting=True)

    def _set_inputs(self) -> None:
        inp = self.hw.device_inputs()
        c = self.core
        c.set_encoder(inp.encoder_position, inp.index_count, inp.index_position)
        c.set_ir_adc(inp.ir_adc)
        c.set_contact(inp.contact)
        c.set_battery_mv(inp.battery_mv)

    def _open_pty(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)           # raw from the start (pyserial also sets it on open)
        os.set_blocking(master, False)
        self._master, self._slave = master, slave
        self.device_path = os.ttyname(slave)
        self._tx_pending = b""
        if self.link:
            tmp = f"{self.link}.{os.getpid()}.tmp"
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
            os.symlink(self.device_path, tmp)
            os.replace(tmp, self.link)          # atomic: a host never sees a half-made link

    def _close_pty(self) -> None:
        if self.link:
            try:
                if os.path.islink(self.link) and os.readlink(self.link) == self.device_path:
                    os.unlink(self.link)
            except OSError:
                pass
        for fd in (self._master, self._slave):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self._master = self._slave = None
        self._tx_pending = b""

    def _wake(self) -> None:
        try:
            os.write(self._wake_w, b"x")
        except OSError:
            pass

    def _read_host(self) -> None:
        if self._master is None:
            return
        while True:
            try:
                data = os.read(self._master, 4096)
            except BlockingIOError:
                return
            except OSError as exc:
                if exc.errno == errno.EIO:       # no host has the port open
                    return
                raise
            if not data:
                return
            self.stats["bytes_from_host"] += len(data)
            if self.record_host_bytes:
                self.host_bytes += data
            if self.core is not None:
                self.core.feed(data)

    def _write_host(self) -> None:
        if self._master is None or self._muted:
            if self.core is not None:        # nobody on the line: the UART sends into the void
                key = "bytes_lost_muted" if self._muted else "bytes_lost_unplugged"
                self.stats[key] += len(self.core.read())
            return
        # Take more from the core only when the pty took the last chunk: when the host does
        # not read, the core's own TX buffer fills and it drops frames (TX_OVERFLOW) as on
        # the board.
        if not self._tx_pending and self.core is not None:
            self._tx_pending = self.core.read()
        if self._tx_pending:
            try:
                n = os.write(self._master, self._tx_pending)
            except BlockingIOError:
                return
            except OSError as exc:
                if exc.errno == errno.EIO:
                    return
                raise
            self.stats["bytes_to_host"] += n
            self._tx_pending = self._tx_pending[n:]

    def _tick(self, dt_us: int) -> None:
        self._t_us += dt_us
        self.hw.advance_to(self._t_us * 1e-6)
        if self.core is not None:
            self._set_inputs()
            # loop() every ms (once at the end of a normal tick; a catch-up jump keeps 1 kHz)
            self.core.advance(dt_us, 0 if dt_us <= 1000 else 1000)
            self.hw.drive(self.core.motor_duty_percent)
        else:
            self.hw.drive(0.0)
        self.stats["ticks"] += 1
        for fn in self._hooks:
            fn(self)

    def _run(self) -> None:
        t0 = time.monotonic()
        tick = self.tick_us
        max_lag_us = 200_000
        try:
            while not self._stop.is_set():
                now_us = int((time.monotonic() - t0) * 1e6)
                with self._lock:
                    self._read_host()
                    lag = now_us - self._t_us
                    if lag > max_lag_us:
                        # the process stalled: one big step instead of a burst of ticks
                        self.stats["late_jumps"] += 1
                        self._tick(lag - lag % tick)
                    while self._t_us + tick <= now_us:
                        self._tick(tick)
                        self._write_host()
                    self._write_host()
                    fds = [self._wake_r] + ([self._master] if self._master is not None else [])
                wait = max(0.0, (self._t_us + tick) / 1e6 - (time.monotonic() - t0))
                try:
                    r, _, _ = select.select(fds, [], [], wait)
                except (OSError, ValueError):
                    r = []          # the pty was closed meanwhile (unplug): next round
                if self._wake_r in r:
                    try:
                        while os.read(self._wake_r, 4096):
                            pass
                    except OSError:
                        pass
        except Exception as exc:  # noqa: BLE001 - report, leave the motor at 0
            self.error = exc
            self.log(f"emulator loop failed: {exc!r}")
            with self._lock:
                self.hw.drive(0.0)
            raise


# ---------------------------------------------------------------------- command line
def _strip_ros_args(argv: Sequence[str]) -> List[str]:
    """Drop ``--ros-args ... [--]`` (``ros2 run`` users add it out of habit)."""
    out, skipping = [], False
    for a in argv:
        if a == "--ros-args":
            skipping = True
        elif skipping and a == "--":
            skipping = False
        elif not skipping:
            out.append(a)
    return out


def _parse_rc(text: str) -> List[int]:
    try:
        w = [int(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--rc wants six comma-separated pulse widths in us, "
                                         f"got {text!r}") from None
    if len(w) != RC_CHANNELS or any(not 0 <= x <= 3000 for x in w):
        raise argparse.ArgumentTypeError(f"--rc wants six pulse widths in 0..3000 us, got {text!r}")
    return w


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="emulated_due",
        description="Emulated Arduino Due: an iajr_sim robot behind a pseudo-terminal, answered "
                    "by the firmware's own core. SIGUSR1 unplugs it, SIGUSR2 plugs it back in.")
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--config", help="robot parameter file (config/<robot>.yaml)")
    src.add_argument("--robot", choices=("fixed_pivot", "basketball", "tapping"),
                     help="a robot with the thesis's Appendix A values (instead of --config)")
    ap.add_argument("--link", help="keep a symlink at this path pointing at the current pty "
                                   "(stable across unplug/replug), e.g. /tmp/iajr_due")
    ap.add_argument("--seed", type=int, help="sensor-noise seed (default: the config's)")
    ap.add_argument("--rc", type=_parse_rc, metavar="W1,...,W6",
                    help="emulate a transmitter that is on with these pulse widths [us] "
                         "(default: no RC signal)")
    ap.add_argument("--tick-ms", type=float, default=1.0, help="emulator step [ms] (1.0)")
    ap.add_argument("--status-period", type=float, default=5.0,
                    help="print a status line every this many seconds (0: never)")
    ap.add_argument("--ground-truth", metavar="CSV",
                    help="write the simulator's ground truth at 100 Hz to this CSV file (t [s], "
                         "body_height [m], in_contact, spinner_angle [rad], spinner_velocity "
                         "[rad/s], duty_percent) for evaluation; never seen by the bridge")
    return ap


GROUND_TRUTH_COLUMNS = ("t", "body_height", "in_contact", "spinner_angle", "spinner_velocity",
                        "duty_percent")


def ground_truth_recorder(fh, every: int = 10):
    """A tick hook writing the ground truth to ``fh`` (CSV) every ``every`` ticks."""
    fh.write(",".join(GROUND_TRUTH_COLUMNS) + "\n")

    def hook(due: EmulatedDue) -> None:
        if due.stats["ticks"] % every:
            return
        gt = due.hw.sim.ground_truth()
        fh.write(f"{due.t:.6f},{gt['body_height']:.9g},{int(bool(gt['in_contact']))},"
                 f"{gt['spinner_angle']:.9g},{gt['spinner_velocity']:.9g},"
                 f"{due.hw.applied_duty():.6g}\n")
    return hook


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = _parser().parse_args(_strip_ros_args(sys.argv[1:] if argv is None else argv))
    from iajr_sim.params import ParameterError, default_config, load_config
    try:
        cfg = load_config(args.config) if args.config else default_config(args.robot)
    except (ParameterError, OSError) as exc:
        print(f"emulated_due: {exc}", file=sys.stderr)
        return 2

    def log(msg):
        print(f"emulated_due: {msg}", flush=True)

    try:
        due = EmulatedDue(cfg, link=args.link, tick_s=args.tick_ms / 1000.0, seed=args.seed,
                          rc_us=args.rc, log=log)
    except Exception as exc:  # noqa: BLE001 - e.g. the firmware library cannot be built
        print(f"emulated_due: {exc}", file=sys.stderr)
        return 2
    truth = None
    if args.ground_truth:
        try:
            truth = open(args.ground_truth, "w", encoding="utf-8")
        except OSError as exc:
            print(f"emulated_due: --ground-truth: {exc}", file=sys.stderr)
            due.stop()
            return 2
        due.add_tick_hook(ground_truth_recorder(truth, max(1, round(10_000 / due.tick_us))))
    requests: List[str] = []
    wake = threading.Event()

    def on_signal(signum, _frame):
        requests.append({signal.SIGUSR1: "unplug", signal.SIGUSR2: "replug"}.get(signum, "stop"))
        wake.set()

    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGUSR1, signal.SIGUSR2):
        signal.signal(s, on_signal)
    path = due.start()
    fw = ".".join(map(str, due.core.firmware_version))
    print(f"emulated Due ready on {path}" + (f" (link {args.link})" if args.link else "")
          + f", pid {os.getpid()}", flush=True)
    log(f"{cfg.robot} robot, firmware core {fw} (protocol v{due.core.protocol_version}); "
        f"SIGUSR1 unplugs, SIGUSR2 replugs, Ctrl-C quits")
    next_status = time.monotonic() + args.status_period
    try:
        while True:
            timeout = (max(0.0, next_status - time.monotonic()) if args.status_period > 0
                       else None)
            wake.wait(timeout)
            wake.clear()
            while requests:
                r = requests.pop(0)
                if r == "stop":
                    return 0
                if r == "unplug":
                    due.unplug()
                elif r == "replug":
                    due.replug()
            if args.status_period > 0 and time.monotonic() >= next_status:
                next_status += args.status_period
                s = due.snapshot()
                gt = due.ground_truth()
                h = gt.get("body_height", math.nan)
                log(f"t={s['t']:.1f} s, {'plugged' if s['plugged'] else 'unplugged'}, "
                    f"firmware {s['state'] or 'off'}, duty {s['duty_percent']:+.1f} %, "
                    f"spinner {gt['spinner_velocity']:+.1f} rad/s"
                    + (f", body height {h:.3f} m" if math.isfinite(h) else ""))
    finally:
        due.stop()
        if truth is not None:
            truth.close()
        log("stopped")


if __name__ == "__main__":
    sys.exit(main())
