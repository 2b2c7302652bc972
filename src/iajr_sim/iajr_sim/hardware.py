"""``SimulatedHardware``: a simulated robot as its microcontroller presents it.

Simulator + sensors (``sensors.py``) + the firmware's safety behaviour, producing the same
``RawSensorFrame`` the hardware bridge decodes off the serial line.  The sim node, the emulated
Due and the control core's sampled closed loop all drive the robot through it::

    hw = SimulatedHardware(load_config('config/basketball.yaml'))
    for _ in range(1000):
        frame = hw.step()                 # advance one sensor period (10 ms), sample
        hw.command(controller(frame))     # PWM duty [%], held until the next command

Firmware behaviour mirrored (docs/protocol.md of iajr_hw_bridge: 10 ms frames, 100 ms command
watchdog): the last accepted duty is held; a non-finite command is refused and forces 0 %
(``command_fault``); 100 ms after the last accepted command the output falls to 0 %
(``watchdog_tripped``) -- at that exact instant, not at the next frame; before the first
command the output is 0 %.  The IR sensor is refreshed at its own 60 Hz instants (the simulator
is stepped to each) and read at the frame times.

With ``external_firmware=True`` the mirror is off: the real firmware core (the emulated Due of
iajr_hw_bridge) does protocol, watchdog and clamping and drives the output itself, so that only
one watchdog is active::

    hw = SimulatedHardware(cfg, external_firmware=True)
    hw.drive(core.motor_duty_percent)     # the duty the firmware drives, held
    hw.advance_to(t)                      # physics (and 60 Hz IR refreshes) up to t [s]
    inp = hw.device_inputs()              # what the Due's HAL reads: raw quadrature, ADC, ...
"""

from __future__ import annotations

import math
from typing import List, NamedTuple, Optional, Sequence

import numpy as np

from .motor import sanitize_duty
from .params import RobotConfig
from .sensor_frame import RC_CHANNELS, RawSensorFrame
from .sensors import ContactSwitch, Encoder, IrSensor
from .simulator import Simulator, make_model

__all__ = ['SimulatedHardware', 'DeviceInputs', 'WATCHDOG_S', 'FRAME_RATE_HZ']

WATCHDOG_S = 0.1        # [s] firmware command watchdog (iajr_hw_bridge protocol CMD_TIMEOUT_US)
FRAME_RATE_HZ = 100.0   # [Hz] sensor frame rate (protocol SENSOR_PERIOD_US)


class DeviceInputs(NamedTuple):
    """The robot as the Due's HAL reads it (firmware/core/iajr_hal.h), raw units."""
    encoder_position: int        # signed 4x quadrature counter since power-up
    index_count: int             # index pulses seen since power-up
    index_position: int          # counter value latched at the last index pulse
    ir_adc: int                  # Sharp IR, ADC counts
    contact: bool                # spring contact switch closed (before the firmware's debounce)
    battery_mv: int              # [mV]


class SimulatedHardware:
    """One simulated robot with its sensors and firmware-like command handling.

    ``SimulatedHardware(cfg_or_model, rate_hz=100.0, watchdog_s=0.1, x0=None, t0=0.0,
    seed=None, max_step=None, external_firmware=False, **model_options)``; ``seed`` overrides
    ``cfg.seed``.  ``external_firmware=True``: no firmware mirror; an external firmware sets the
    output with ``drive()`` (``command()`` is refused).
    """

    def __init__(self, cfg_or_model, rate_hz: float = FRAME_RATE_HZ,
                 watchdog_s: float = WATCHDOG_S, x0=None, t0: float = 0.0,
                 seed: Optional[int] = None, max_step: Optional[float] = None,
                 external_firmware: bool = False, **model_options):
        if not (math.isfinite(rate_hz) and rate_hz > 0.0):
            raise ValueError(f'rate_hz must be > 0, got {rate_hz!r}')
        if not (math.isfinite(watchdog_s) and watchdog_s > 0.0):
            raise ValueError(f'watchdog_s must be > 0, got {watchdog_s!r}')
        self.model = make_model(cfg_or_model, **model_options)
        self.cfg: RobotConfig = self.model.cfg
        self.sim = Simulator(self.model, x0=x0, t0=t0, max_step=max_step)
        self.period = 1.0 / rate_hz
        self.watchdog_s = float(watchdog_s)
        self.rng = np.random.default_rng(self.cfg.seed if seed is None else seed)
        s = self.cfg.sensors
        truth = self.model.sensor_truth(self.sim.x)
        self.encoder = Encoder(s.encoder, self.cfg.spinner.delta_theta, truth['theta'])
        self.ir = IrSensor(s.ir, self.rng)
        self.ir._next = t0 + s.ir.refresh_phase
        self.contact = ContactSwitch(s.contact, truth['spring_compression'])
        self._cmd = 0.0               # last accepted duty [%]
        self._t_cmd: Optional[float] = None
        self._fault = False           # a command was refused (latched until the next good one)
        self._tripped = False
        self.rc_us = (0,) * RC_CHANNELS
        self.seq = 0
        self._k = 0                   # frames since t0
        self._t0 = float(t0)
        self.commands = 0
        self.refused_commands = 0
        self._last_frame: Optional[RawSensorFrame] = None
        self.external_firmware = bool(external_firmware)
        self._driven = 0.0            # external firmware: duty at the driver [%]
        self._sample_ir_if_due()

    # ---- host side ------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.sim.t

    def command(self, duty) -> bool:
        """Send a PWM duty [%] now.  Returns False (and forces 0 %) for a non-finite command."""
        if self.external_firmware:
            raise RuntimeError('SimulatedHardware(external_firmware=True): the external firmware '
                               'handles commands; set its output with drive()')
        v, bad = sanitize_duty(duty)
        self.commands += 1
        if bad:
            self.refused_commands += 1
            self._fault = True
            self._cmd = 0.0
            self._t_cmd = None
            return False
        self._fault = False
        self._tripped = False
        self._cmd = v
        self._t_cmd = self.sim.t
        return True

    def set_rc(self, channels: Sequence[int]) -> None:
        ch = tuple(int(c) for c in channels)
        if len(ch) != RC_CHANNELS:
            raise ValueError(f'expected {RC_CHANNELS} RC channels, got {len(ch)}')
        self.rc_us = ch

    def drive(self, duty: float) -> None:
        """External firmware: the duty [%] its output drives from now on (held until the next
        call).  Must be finite and within +/-100 % -- the firmware refuses and clamps before."""
        if not self.external_firmware:
            raise RuntimeError('drive() needs SimulatedHardware(external_firmware=True); '
                               'use command() to go through the firmware mirror')
        d = float(duty)
        if not (math.isfinite(d) and abs(d) <= 100.0):
            raise ValueError(f'driven duty must be finite and within +/-100 %, got {duty!r}')
        self._driven = d

    def applied_duty(self) -> float:
        """[%] duty at the motor driver right now."""
        if self.external_firmware:
            return self._driven
        if self._t_cmd is None:
            return 0.0
        return self._cmd

    # ---- time -----------------------------------------------------------------------------
    def _advance_to(self, t_target: float) -> None:
        """Step the simulator to ``t_target`` honouring the watchdog cut and IR refreshes."""
        while self.sim.t < t_target - 1e-12:
            t = self.sim.t
            nxt = t_target
            cut = None
            if self._t_cmd is not None:
                cut = self._t_cmd + self.watchdog_s
                if cut <= t + 1e-12:
                    self._expire()
                    cut = None
                elif cut < nxt:
                    nxt = cut
            if self.ir.next_refresh < nxt - 1e-12:
                nxt = max(self.ir.next_refresh, t)
            if nxt > t:
                self.sim.step(nxt - t, self.applied_duty())
            if cut is not None and self.sim.t >= cut - 1e-12:
                self._expire()
            self._sample_ir_if_due()

    def _expire(self):
        self._cmd = 0.0
        self._t_cmd = None
        self._tripped = True

    def _sample_ir_if_due(self):
        while self.ir.next_refresh <= self.sim.t + 1e-12:
            truth = self.model.sensor_truth(self.sim.x)
            self.ir.refresh(self.sim.t, truth['ir_distance'])
            # keep the encoder's index logic fed with intermediate angles too
            self.encoder.position(truth['theta'])

    def advance_to(self, t: float) -> None:
        """Advance the physics to time ``t`` [s] (with the 60 Hz IR refreshes and, without an
        external firmware, the watchdog cut) without sampling a frame."""
        self._advance_to(float(t))

    def device_inputs(self) -> DeviceInputs:
        """Sample the sensors as the Due's HAL reads them now: raw quadrature counter and index
        latch, IR ADC, contact switch, battery."""
        truth = self.model.sensor_truth(self.sim.x)
        pos, n_index, at_index = self.encoder.quadrature(truth['theta'])
        return DeviceInputs(pos, n_index, at_index, self.ir.read(),
                            self.contact.sample(truth['spring_compression']),
                            int(round(self.cfg.motor.V_b * 1000.0)))

    def reset_encoder(self) -> None:
        """Power-up of the encoder counter at the current angle (the Due rebooted): counts are
        relative to here again until the next index pulse."""
        truth = self.model.sensor_truth(self.sim.x)
        self.encoder = Encoder(self.cfg.sensors.encoder, self.cfg.spinner.delta_theta,
                               truth['theta'])

    def frame(self) -> RawSensorFrame:
        """Sample all sensors at the current time."""
        truth = self.model.sensor_truth(self.sim.x)
        count, rev, idx = self.encoder.sample(truth['theta'])
        contact = self.contact.sample(truth['spring_compression'])
        f = RawSensorFrame(
            timestamp_us=int(round(self.sim.t * 1e6)), encoder_count=count, revolutions=rev,
            index_seen=idx, ir_adc=self.ir.read(), contact=contact,
            battery_mv=int(round(self.cfg.motor.V_b * 1000.0)), rc_us=self.rc_us,
            duty_applied=self.applied_duty(), watchdog_tripped=self._tripped,
            command_fault=self._fault, seq=self.seq)
        self.seq = (self.seq + 1) & 0xFFFF
        self._last_frame = f
        return f

    def step(self) -> RawSensorFrame:
        """Advance one sensor period and return the frame sampled at its end."""
        self._k += 1
        self._advance_to(self._t0 + self._k * self.period)
        return self.frame()

    def run(self, duration: float, controller=None) -> List[RawSensorFrame]:
        """Frames over ``duration`` [s]; ``controller(frame) -> duty`` (optional) is called on
        every frame and its duty commanded, as a sampled-data loop would."""
        n = int(round(duration / self.period))
        out = []
        for _ in range(n):
            f = self.step()
            out.append(f)
            if controller is not None:
                self.command(controller(f))
        return out

    def ground_truth(self) -> dict:
        gt = self.sim.ground_truth()
        truth = self.model.sensor_truth(self.sim.x)
        gt.update(ir_distance_true=truth['ir_distance'],
                  spring_compression=truth['spring_compression'],
                  watchdog_tripped=self._tripped, refused_commands=self.refused_commands)
        return gt
