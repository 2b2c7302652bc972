"""ctypes binding to the host build of the firmware's portable core (firmware/, C ABI in
firmware/host/iajr_fw_c.h), so that the emulated Due answers on the serial line with the very
code that runs on the board.

    core = FirmwareCore()                  # builds firmware/build/host/libiajr_fw.so if needed
    core.set_encoder(1234)                 # sensor inputs, as the HAL would read them
                                           # (the encoder's from iajr_sim: Encoder.quadrature)
    core.feed(wire_bytes_from_host)
    core.advance(10_000)                   # 10 ms of loop() at 1 kHz
    reply = core.read()                    # bytes the firmware sent
    duty = core.motor_duty_percent         # what it drives the motor driver with

The library is found through IAJR_FIRMWARE_LIB (a path to the .so), else built on demand with
`make -C firmware host-lib` in the source tree (found from IAJR_FIRMWARE_DIR, this file's
location, or the working directory). No rclpy here.
"""
from __future__ import annotations

import collections
import ctypes
import os
import subprocess
import threading
from pathlib import Path
from typing import Dict, Optional, Sequence, Tuple

__all__ = ["ABI_VERSION", "FirmwareLibraryError", "FirmwareCore", "CoreStatus",
           "firmware_dir", "library_path", "load_library"]

ABI_VERSION = 1
LIB_NAME = "libiajr_fw.so"
ENV_LIB = "IAJR_FIRMWARE_LIB"
ENV_DIR = "IAJR_FIRMWARE_DIR"
RC_CHANNELS = 6


class FirmwareLibraryError(RuntimeError):
    pass


class _Config(ctypes.Structure):
    _fields_ = [
        ("sensor_period_us", ctypes.c_uint32),
        ("cmd_timeout_us", ctypes.c_uint32),
        ("link_timeout_us", ctypes.c_uint32),
        ("hello_period_us", ctypes.c_uint32),
        ("warning_period_us", ctypes.c_uint32),
        ("contact_debounce_us", ctypes.c_uint32),
        ("rc_timeout_us", ctypes.c_uint32),
        ("low_battery_delay_us", ctypes.c_uint32),
        ("driver_fault_filter_us", ctypes.c_uint32),
        ("counts_per_rev", ctypes.c_uint16),
        ("low_battery_mv", ctypes.c_uint16),
        ("battery_recover_mv", ctypes.c_uint16),
        ("rc_min_us", ctypes.c_uint16),
        ("rc_max_us", ctypes.c_uint16),
        ("rc_channel_mask", ctypes.c_uint8),
        ("name", ctypes.c_char * 8),
    ]


class _Status(ctypes.Structure):
    _fields_ = [
        ("state", ctypes.c_uint8),
        ("peer_version", ctypes.c_uint8),
        ("duty_cp", ctypes.c_int16),
        ("flags", ctypes.c_uint16),
        ("last_cmd_seq", ctypes.c_uint16),
    ] + [(name, ctypes.c_uint32) for name in (
        "sessions", "rx_good", "rx_crc_errors", "rx_too_long", "rx_wrong_version", "rx_nacked",
        "host_seq_drops", "tx_frames", "tx_dropped", "cmd_accepted", "cmd_refused",
        "cmd_clamped", "watchdog_trips", "link_losses", "low_battery_trips",
        "driver_fault_trips", "encoder_corrections")] + [
        ("last_encoder_correction", ctypes.c_int32),
        ("faults_sent", ctypes.c_uint32),
    ]


#: Snapshot of the core's counters (fields of iajr_fw_status); state 0 = waiting, 1 = linked.
CoreStatus = collections.namedtuple("CoreStatus", [f for f, _ in _Status._fields_])

_lock = threading.Lock()
_loaded: Dict[str, ctypes.CDLL] = {}


def firmware_dir() -> Optional[Path]:
    """The firmware/ folder of the source tree, or None."""
    candidates = []
    if os.environ.get(ENV_DIR):
        candidates.append(Path(os.environ[ENV_DIR]))
    here = Path(__file__).resolve()
    candidates += [p / "firmware" for p in here.parents]
    cwd = Path.cwd().resolve()
    candidates += [p / "firmware" for p in (cwd, *cwd.parents)]
    for c in candidates:
        if (c / "Makefile").is_file() and (c / "core" / "iajr_firmware.h").is_file():
            return c
    return None


def library_path(build: bool = True) -> Path:
    """Path of libiajr_fw.so; with build=True runs `make host-lib` first (a no-op when current)."""
    env = os.environ.get(ENV_LIB)
    if env:
        p = Path(env)
        if not p.is_file():
            raise FirmwareLibraryError(f"{ENV_LIB}={env} does not exist")
        return p
    fw = firmware_dir()
    if fw is None:
        raise FirmwareLibraryError(
            "cannot find the firmware sources (firmware/Makefile) to build the host library of "
            f"the firmware core; run from the iajr source tree, or set {ENV_DIR} to the firmware "
            f"folder or {ENV_LIB} to a built {LIB_NAME}")
    lib = fw / "build" / "host" / LIB_NAME
    if build:
        try:
            r = subprocess.run(["make", "-s", "-C", str(fw), "host-lib"], capture_output=True,
                               text=True, timeout=300)
        except FileNotFoundError:
            r = None
        if r is None or r.returncode != 0:
            detail = "make not found" if r is None else (r.stderr or r.stdout).strip()[-2000:]
            if not lib.is_file():
                raise FirmwareLibraryError(
                    f"building the firmware core's host library failed (make -C {fw} host-lib; "
                    f"needs make and g++): {detail}")
    if not lib.is_file():
        raise FirmwareLibraryError(f"{lib} is missing: build it with `make -C {fw} host-lib` "
                                   f"(needs g++), or set {ENV_LIB}")
    return lib


def load_library(path: Optional[os.PathLike] = None, build: bool = True) -> ctypes.CDLL:
    with _lock:
        p = str(Path(path) if path else library_path(build))
        if p in _loaded:
            return _loaded[p]
        lib = ctypes.CDLL(p)
        c = ctypes
        P = c.c_void_p
        sig = {
            "iajr_fw_abi_version": (c.c_uint32, []),
            "iajr_fw_protocol_version": (c.c_uint8, []),
            "iajr_fw_firmware_version": (None, [c.POINTER(c.c_uint8)]),
            "iajr_fw_sizeof_config": (c.c_size_t, []),
            "iajr_fw_sizeof_status": (c.c_size_t, []),
            "iajr_fw_default_config": (None, [c.POINTER(_Config)]),
            "iajr_fw_create": (P, [c.POINTER(_Config), c.c_uint64, c.c_uint8]),
            "iajr_fw_destroy": (None, [P]),
            "iajr_fw_feed": (c.c_size_t, [P, c.c_char_p, c.c_size_t]),
            "iajr_fw_read": (c.c_size_t, [P, c.c_char_p, c.c_size_t]),
            "iajr_fw_pending_output": (c.c_size_t, [P]),
            "iajr_fw_set_tx_capacity": (None, [P, c.c_size_t]),
            "iajr_fw_step": (None, [P]),
            "iajr_fw_advance": (None, [P, c.c_uint32, c.c_uint32]),
            "iajr_fw_now_us": (c.c_uint64, [P]),
            "iajr_fw_set_encoder": (None, [P, c.c_int32, c.c_uint32, c.c_int32]),
            "iajr_fw_set_ir_adc": (None, [P, c.c_uint16]),
            "iajr_fw_set_battery_mv": (None, [P, c.c_uint16]),
            "iajr_fw_set_contact": (None, [P, c.c_int]),
            "iajr_fw_set_rc": (None, [P, c.POINTER(c.c_uint16), c.c_int]),
            "iajr_fw_set_driver_fault": (None, [P, c.c_int]),
            "iajr_fw_motor_duty_cp": (c.c_int32, [P]),
            "iajr_fw_motor_writes": (c.c_uint32, [P]),
            "iajr_fw_watchdog_kicks": (c.c_uint32, [P]),
            "iajr_fw_get_status": (None, [P, c.POINTER(_Status)]),
        }
        for name, (res, args) in sig.items():
            try:
                fn = getattr(lib, name)
            except AttributeError:
                raise FirmwareLibraryError(f"{p} lacks {name}: rebuild it (make -C firmware "
                                           "clean host-lib)") from None
            fn.restype = res
            fn.argtypes = args
        abi = lib.iajr_fw_abi_version()
        if abi != ABI_VERSION:
            raise FirmwareLibraryError(f"{p} has C ABI version {abi}, this binding expects "
                                       f"{ABI_VERSION}: rebuild it (make -C firmware host-lib)")
        if (lib.iajr_fw_sizeof_config() != ctypes.sizeof(_Config)
                or lib.iajr_fw_sizeof_status() != ctypes.sizeof(_Status)):
            raise FirmwareLibraryError(f"{p}: struct layouts differ from the binding's")
        _loaded[p] = lib
        return lib


class FirmwareCore:
    """One instance of the firmware core on a simulated HAL. Not thread-safe."""

    def __init__(self, config: Optional[Dict[str, object]] = None, *, start_time_us: int = 0,
                 reset_cause: int = 0, library: Optional[os.PathLike] = None, build: bool = True):
        self._lib = load_library(library, build)
        cfg = _Config()
        self._lib.iajr_fw_default_config(ctypes.byref(cfg))
        known = {f for f, _ in _Config._fields_}
        for key, value in (config or {}).items():
            if key not in known:
                raise ValueError(f"unknown firmware core setting {key!r}; known: {sorted(known)}")
            if key == "name":
                value = str(value).encode("ascii")
                if len(value) > 8:
                    raise ValueError("name longer than 8 ASCII characters")
            setattr(cfg, key, value)
        self._cfg = cfg
        self._h = self._lib.iajr_fw_create(ctypes.byref(cfg), int(start_time_us), int(reset_cause))
        if not self._h:
            raise MemoryError("iajr_fw_create failed")
        self._buf = ctypes.create_string_buffer(65536)

    # life cycle
    def close(self) -> None:
        if getattr(self, "_h", None):
            self._lib.iajr_fw_destroy(self._h)
            self._h = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        self.close()

    def _handle(self):
        if not self._h:
            raise RuntimeError("FirmwareCore is closed")
        return self._h

    # facts
    @staticmethod
    def default_config(library: Optional[os.PathLike] = None) -> Dict[str, object]:
        lib = load_library(library)
        cfg = _Config()
        lib.iajr_fw_default_config(ctypes.byref(cfg))
        return {f: (getattr(cfg, f).decode("ascii") if f == "name" else getattr(cfg, f))
                for f, _ in _Config._fields_}

    @property
    def protocol_version(self) -> int:
        return self._lib.iajr_fw_protocol_version()

    @property
    def firmware_version(self) -> Tuple[int, int, int]:
        out = (ctypes.c_uint8 * 3)()
        self._lib.iajr_fw_firmware_version(out)
        return tuple(out)

    @property
    def counts_per_rev(self) -> int:
        return self._cfg.counts_per_rev

    # serial line
    def feed(self, data: bytes) -> int:
        """Bytes from the host; returns how many fit in the 4096-byte receive buffer."""
        data = bytes(data)
        return self._lib.iajr_fw_feed(self._handle(), data, len(data))

    def read(self, max_bytes: int = 65536) -> bytes:
        """Bytes the firmware has sent since the last read."""
        n = self._lib.iajr_fw_read(self._handle(), self._buf, min(max_bytes, len(self._buf)))
        return self._buf.raw[:n]

    @property
    def pending_output(self) -> int:
        return self._lib.iajr_fw_pending_output(self._handle())

    def set_tx_capacity(self, nbytes: int) -> None:
        self._lib.iajr_fw_set_tx_capacity(self._handle(), int(nbytes))

    # time
    def step(self) -> None:
        self._lib.iajr_fw_step(self._handle())

    def advance(self, dt_us: int, loop_period_us: int = 1000) -> None:
        """Advance the clock by dt_us, running loop() every loop_period_us (0: once at the end)."""
        if dt_us < 0:
            raise ValueError("time only moves forward")
        self._lib.iajr_fw_advance(self._handle(), int(dt_us), int(loop_period_us))

    @property
    def now_us(self) -> int:
        return self._lib.iajr_fw_now_us(self._handle())

    # sensor inputs
    def set_encoder(self, position: int, index_count: int = 0, index_position: int = 0) -> None:
        self._lib.iajr_fw_set_encoder(self._handle(), _wrap_i32(position), index_count & 0xFFFFFFFF,
                                      _wrap_i32(index_position))

    def set_ir_adc(self, adc: int) -> None:
        self._lib.iajr_fw_set_ir_adc(self._handle(), max(0, min(0xFFFF, int(adc))))

    def set_battery_mv(self, mv: int) -> None:
        self._lib.iajr_fw_set_battery_mv(self._handle(), max(0, min(0xFFFF, int(mv))))

    def set_contact(self, closed: bool) -> None:
        self._lib.iajr_fw_set_contact(self._handle(), 1 if closed else 0)

    def set_rc(self, widths_us: Optional[Sequence[int]] = None, transmitting: bool = True) -> None:
        arr = None
        if widths_us is not None:
            if len(widths_us) != RC_CHANNELS:
                raise ValueError(f"need {RC_CHANNELS} RC channel widths")
            arr = (ctypes.c_uint16 * RC_CHANNELS)(*[max(0, min(0xFFFF, int(w))) for w in widths_us])
        self._lib.iajr_fw_set_rc(self._handle(), arr, 1 if transmitting else 0)

    def set_driver_fault(self, fault: bool) -> None:
        self._lib.iajr_fw_set_driver_fault(self._handle(), 1 if fault else 0)

    # outputs
    @property
    def motor_duty_cp(self) -> int:
        """Signed duty the core drives (PWM magnitude + direction pin), in 0.01 %."""
        return self._lib.iajr_fw_motor_duty_cp(self._handle())

    @property
    def motor_duty_percent(self) -> float:
        return self.motor_duty_cp / 100.0

    @property
    def motor_writes(self) -> int:
        return self._lib.iajr_fw_motor_writes(self._handle())

    @property
    def watchdog_kicks(self) -> int:
        return self._lib.iajr_fw_watchdog_kicks(self._handle())

    def status(self) -> CoreStatus:
        s = _Status()
        self._lib.iajr_fw_get_status(self._handle(), ctypes.byref(s))
        return CoreStatus(*(getattr(s, f) for f, _ in _Status._fields_))


def _wrap_i32(v: int) -> int:
    v = int(v) & 0xFFFFFFFF
    return v - (1 << 32) if v & 0x80000000 else v
