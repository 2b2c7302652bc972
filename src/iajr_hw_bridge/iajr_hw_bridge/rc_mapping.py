"""RC receiver channels -> the axes and buttons of the ``sensor_msgs/Joy`` on ``iajr/rc``.

Pure Python, no rclpy. The Due measures the FS-R6B's six servo pulses (docs/protocol.md s. 3.3,
``rc_us``, 0 = no valid pulse); the bridge turns them into the Joy layout that the control node
reads and that a user can publish by hand (``ros2 topic pub iajr/rc sensor_msgs/msg/Joy``):

===========  =====================================================================
``axes[0]``  speed: the ``speed_channel`` pulse, ``min_us .. max_us`` -> -1 .. +1
``axes[1]``  gain: the ``gain_channel`` pulse, same scaling
``axes[2+i]`` channel i+1, same scaling (all six, for other uses, e.g. steering)
``buttons[0]`` enable (dead-man): 1 while the ``enable_channel`` pulse is above
             ``switch_threshold_us``
``buttons[1+i]`` channel i+1 above ``switch_threshold_us``
===========  =====================================================================

The indices are ``JOY_AXIS_SPEED``, ``JOY_AXIS_GAIN``, ``JOY_AXIS_CHANNEL0``,
``JOY_BUTTON_ENABLE``, ``JOY_BUTTON_CHANNEL0`` below. Pulses outside ``min_us .. max_us`` (but
still valid, 800-2200 us) saturate at -1/+1; channels listed in ``inverted`` are mirrored.

While the signal is lost -- the firmware's RC_LOST flag, or no valid pulse on one of the mapped
channels -- ``joy()`` returns None and the bridge publishes nothing, so the control node's RC
timeout fires (a receiver that holds its outputs on loss must be set to an out-of-range
failsafe, docs/protocol.md s. 8).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

__all__ = ["RcMapping", "RcMappingError", "JoyValues", "RC_CHANNELS", "JOY_AXIS_SPEED",
           "JOY_AXIS_GAIN", "JOY_AXIS_CHANNEL0", "JOY_BUTTON_ENABLE", "JOY_BUTTON_CHANNEL0"]

RC_CHANNELS = 6
JOY_AXIS_SPEED = 0
JOY_AXIS_GAIN = 1
JOY_AXIS_CHANNEL0 = 2
JOY_BUTTON_ENABLE = 0
JOY_BUTTON_CHANNEL0 = 1


class RcMappingError(ValueError):
    """A bad mapping setting; ``name`` is the setting (the bridge prefixes its parameter path)."""

    def __init__(self, name: str, message: str):
        super().__init__(f"{name}: {message}")
        self.name = name


@dataclass(frozen=True)
class JoyValues:
    axes: List[float]
    buttons: List[int]


@dataclass(frozen=True)
class RcMapping:
    """Which receiver channel (1..6) does what, and the pulse range that spans -1..+1.

    Defaults for the thesis's FlySky FS-T6: throttle stick (channel 3, does not spring back)
    sets the speed, the VrB knob (channel 6) the gain, switch SwA (channel 5) enables.
    """

    enable_channel: int = 5
    speed_channel: int = 3
    gain_channel: int = 6
    min_us: float = 1000.0
    max_us: float = 2000.0
    switch_threshold_us: float = 1500.0
    inverted: Tuple[int, ...] = ()

    def __post_init__(self):
        for name in ("enable_channel", "speed_channel", "gain_channel"):
            ch = getattr(self, name)
            if isinstance(ch, bool) or not isinstance(ch, int) or not 1 <= ch <= RC_CHANNELS:
                raise RcMappingError(name, f"must be a receiver channel 1..{RC_CHANNELS}, "
                                           f"got {ch!r}")
        if self.speed_channel == self.gain_channel:
            raise RcMappingError("gain_channel", f"must differ from speed_channel "
                                                 f"({self.speed_channel})")
        for name in ("min_us", "max_us", "switch_threshold_us"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 < v < 5000):
                raise RcMappingError(name, f"must be a pulse width in us (0..5000), got {v!r}")
        if not self.max_us > self.min_us:
            raise RcMappingError("max_us", f"must exceed min_us={self.min_us}, got {self.max_us}")
        if not self.min_us <= self.switch_threshold_us <= self.max_us:
            raise RcMappingError("switch_threshold_us", f"must lie within min_us..max_us "
                                 f"({self.min_us}..{self.max_us}), got {self.switch_threshold_us}")
        inv = tuple(self.inverted)
        for ch in inv:
            if isinstance(ch, bool) or not isinstance(ch, int) or not 1 <= ch <= RC_CHANNELS:
                raise RcMappingError("inverted", f"channels must be 1..{RC_CHANNELS}, got {ch!r}")
        object.__setattr__(self, "inverted", inv)

    def axis(self, channel: int, width_us: int) -> float:
        """Pulse width of ``channel`` (1..6) -> -1..+1 (mid-range 0), saturated."""
        mid = 0.5 * (self.min_us + self.max_us)
        v = (width_us - mid) / (0.5 * (self.max_us - self.min_us))
        v = max(-1.0, min(1.0, v))
        return -v if channel in self.inverted else v

    def switch(self, channel: int, width_us: int) -> int:
        on = width_us > self.switch_threshold_us
        return int(not on if channel in self.inverted else on)

    def lost(self, rc_us: Sequence[int], rc_lost_flag: bool) -> bool:
        """True while the RC signal counts as lost (nothing is published then)."""
        if rc_lost_flag or len(rc_us) != RC_CHANNELS:
            return True
        return any(rc_us[ch - 1] == 0
                   for ch in (self.enable_channel, self.speed_channel, self.gain_channel))

    def joy(self, rc_us: Sequence[int], rc_lost_flag: bool = False) -> Optional[JoyValues]:
        """The Joy axes and buttons for one set of pulse widths, or None while RC is lost."""
        if self.lost(rc_us, rc_lost_flag):
            return None
        chans = range(1, RC_CHANNELS + 1)
        axes = [self.axis(self.speed_channel, rc_us[self.speed_channel - 1]),
                self.axis(self.gain_channel, rc_us[self.gain_channel - 1])]
        axes += [self.axis(ch, rc_us[ch - 1]) for ch in chans]
        buttons = [self.switch(self.enable_channel, rc_us[self.enable_channel - 1])]
        buttons += [self.switch(ch, rc_us[ch - 1]) for ch in chans]
        return JoyValues(axes, buttons)
