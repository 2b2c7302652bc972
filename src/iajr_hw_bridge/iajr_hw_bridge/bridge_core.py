"""What the bridge node does with each SENSOR frame, without rclpy.

A protocol ``SensorFrame`` becomes iajr_sim's ``RawSensorFrame`` (the mapping documented in
``iajr_sim.sensor_frame``), which the same ``SensorDecoder`` as the sim node converts to SI
(encoder angle, backward-difference velocity, IR distance by thesis eq 5.1, contact, battery);
``iajr_sim.ros_interface.sensor_messages`` then builds the very messages the sim node
publishes. The RC pulse widths become Joy values (``rc_mapping``), decimated to the RC rate.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from iajr_sim.sensor_frame import RawSensorFrame, SensorDecoder, SensorReading

from .protocol import SensorFlag, SensorFrame
from .rc_mapping import JoyValues, RcMapping

__all__ = ["raw_frame", "BridgeCore", "ProcessedFrame", "DeviceClock"]


def raw_frame(s: SensorFrame, device_time_us: int, seq: int,
              command_fault: bool = False) -> RawSensorFrame:
    """Protocol SENSOR frame -> ``RawSensorFrame`` (``device_time_us``: its ``t_us`` unwrapped;
    ``command_fault``: the bridge refused the last command, NaN/inf/out of range, and sent 0 %
    in its place -- the firmware never sees such a command, so the frame cannot say it)."""
    return RawSensorFrame(
        timestamp_us=int(device_time_us), encoder_count=s.count, revolutions=s.revolutions,
        index_seen=s.has(SensorFlag.INDEX_SEEN), ir_adc=s.ir_adc,
        contact=s.has(SensorFlag.CONTACT), battery_mv=s.battery_mv, rc_us=tuple(s.rc_us),
        duty_applied=s.duty_percent, watchdog_tripped=s.has(SensorFlag.WATCHDOG_TRIPPED),
        command_fault=bool(command_fault), seq=seq)


class DeviceClock:
    """Header stamps at the device's sample times: device microseconds -> host nanoseconds.

    Controllers difference the stamps (the control node's speed is d(angle)/d(stamp)), so the
    stamps must be the sample times, 10 ms apart as the firmware's schedule, not the arrival
    times, which jitter with the serial link and the host's scheduling. ``stamp = device time +
    offset``: the offset starts at the first frame's ``arrival - device time`` and follows the
    fastest arrivals -- it drops at once when a frame arrives sooner (stamps are never later than
    the arrival) and rises by at most ``max_drift_ppm`` of the elapsed device time (crystal
    drift; between two fastest arrivals a stamp interval is off by at most that fraction). A
    stamp lagging its arrival by more than ``max_lag_s`` (the host clock stepped, or the device's
    clock runs slow) re-anchors the offset (counted in ``reanchors``); ``reset()`` on every new
    session.
    """

    def __init__(self, max_drift_ppm: float = 50.0, max_lag_s: float = 1.0):
        self.max_drift = max_drift_ppm * 1e-6
        self.max_lag_ns = int(max_lag_s * 1e9)
        self.reanchors = 0
        self.reset()

    def reset(self) -> None:
        self._offset_ns: Optional[int] = None
        self._last_dev_us: Optional[int] = None

    def stamp_ns(self, device_us: int, arrival_ns: int) -> int:
        dev_ns = int(device_us) * 1000
        off = int(arrival_ns) - dev_ns            # arrival latency + clock offset
        if self._offset_ns is None:
            self._offset_ns = off
        elif off < self._offset_ns:
            self._offset_ns = off                 # a faster frame: never stamp in the future
        else:
            if self._last_dev_us is not None and device_us > self._last_dev_us:
                slew = int((device_us - self._last_dev_us) * 1000 * self.max_drift)
                self._offset_ns = min(off, self._offset_ns + slew)
            if off - self._offset_ns > self.max_lag_ns:
                self._offset_ns = off
                self.reanchors += 1
        self._last_dev_us = device_us
        return dev_ns + self._offset_ns


@dataclass(frozen=True)
class ProcessedFrame:
    stamp_ns: Optional[int]       # header stamp [ns, host clock] (None without an arrival time)
    raw: RawSensorFrame
    reading: SensorReading
    joy: Optional[JoyValues]      # None: no RC message this frame (decimated, or RC lost)
    rc_lost: bool


class BridgeCore:
    """Per-session state of the conversion: the velocity estimator and the RC decimation.

    ``rc_every``: publish RC on every n-th frame (100 Hz frames / 50 Hz RC -> 2).
    """

    def __init__(self, decoder: SensorDecoder, rc: RcMapping, rc_every: int = 2,
                 clock: Optional[DeviceClock] = None):
        if rc_every < 1:
            raise ValueError("rc_every must be >= 1")
        self.clock = clock or DeviceClock()
        self.decoder = decoder
        self.rc = rc
        self.rc_every = int(rc_every)
        self._k = 0
        self.rc_lost: Optional[bool] = None     # None until the first frame

    def new_session(self) -> None:
        """A new session (or the first): no backward difference across the gap."""
        self.decoder.velocity.reset()
        self.clock.reset()
        self._k = 0

    def process(self, s: SensorFrame, device_time_us: int, seq: int,
                command_fault: bool = False,
                arrival_ns: Optional[int] = None) -> ProcessedFrame:
        """``arrival_ns``: when the frame arrived, on the clock the stamps are on."""
        raw = raw_frame(s, device_time_us, seq, command_fault)
        stamp = None if arrival_ns is None else self.clock.stamp_ns(device_time_us, arrival_ns)
        reading = self.decoder.decode(raw)
        lost = self.rc.lost(s.rc_us, s.has(SensorFlag.RC_LOST))
        self.rc_lost = lost
        joy = None
        if self._k % self.rc_every == 0 and not lost:
            joy = self.rc.joy(s.rc_us, False)
        self._k += 1
        return ProcessedFrame(stamp, raw, reading, joy, lost)
