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

__all__ = ["raw_frame", "BridgeCore", "ProcessedFrame"]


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


@dataclass(frozen=True)
class ProcessedFrame:
    raw: RawSensorFrame
    reading: SensorReading
    joy: Optional[JoyValues]      # None: no RC message this frame (decimated, or RC lost)
    rc_lost: bool


class BridgeCore:
    """Per-session state of the conversion: the velocity estimator and the RC decimation.

    ``rc_every``: publish RC on every n-th frame (100 Hz frames / 50 Hz RC -> 2).
    """

    def __init__(self, decoder: SensorDecoder, rc: RcMapping, rc_every: int = 2):
        if rc_every < 1:
            raise ValueError("rc_every must be >= 1")
        self.decoder = decoder
        self.rc = rc
        self.rc_every = int(rc_every)
        self._k = 0
        self.rc_lost: Optional[bool] = None     # None until the first frame

    def new_session(self) -> None:
        """A new session (or the first): no backward difference across the gap."""
        self.decoder.velocity.reset()
        self._k = 0

    def process(self, s: SensorFrame, device_time_us: int, seq: int,
                command_fault: bool = False) -> ProcessedFrame:
        raw = raw_frame(s, device_time_us, seq, command_fault)
        reading = self.decoder.decode(raw)
        lost = self.rc.lost(s.rc_us, s.has(SensorFlag.RC_LOST))
        self.rc_lost = lost
        joy = None
        if self._k % self.rc_every == 0 and not lost:
            joy = self.rc.joy(s.rc_us, False)
        self._k += 1
        return ProcessedFrame(raw, reading, joy, lost)
