"""ROS-free pieces of the bridge node: RC channels -> Joy values, SENSOR frame -> RawSensorFrame
-> SI through iajr_sim's SensorDecoder, RC decimation and the per-session velocity restart."""
import math

import pytest

import hw_bridge_paths  # noqa: F401

from iajr_hw_bridge import protocol as p
from iajr_hw_bridge.bridge_core import BridgeCore, DeviceClock, raw_frame
from iajr_hw_bridge.rc_mapping import (JOY_AXIS_CHANNEL0, JOY_AXIS_GAIN, JOY_AXIS_SPEED,
                                       JOY_BUTTON_CHANNEL0, JOY_BUTTON_ENABLE, RcMapping,
                                       RcMappingError)
from iajr_sim.sensor_frame import SensorDecoder

F = p.SensorFlag


def test_axes_scale_1000_2000_us_to_minus_one_plus_one_and_saturate():
    m = RcMapping()
    assert [m.axis(3, w) for w in (1000, 1250, 1500, 1750, 2000)] == [-1.0, -0.5, 0.0, 0.5, 1.0]
    assert m.axis(3, 800) == -1.0 and m.axis(3, 2200) == 1.0
    inv = RcMapping(inverted=(3,))
    assert inv.axis(3, 1750) == -0.5 and inv.axis(4, 1750) == 0.5
    assert (m.switch(5, 1501), m.switch(5, 1500), inv.switch(3, 1900)) == (1, 0, 0)


def test_joy_layout_speed_gain_then_all_channels_enable_then_all_switches():
    m = RcMapping(enable_channel=1, speed_channel=2, gain_channel=4)
    rc = (1900, 1250, 1500, 2000, 1000, 1600)
    j = m.joy(rc)
    assert j.axes[JOY_AXIS_SPEED] == -0.5 and j.axes[JOY_AXIS_GAIN] == 1.0
    assert j.axes[JOY_AXIS_CHANNEL0:] == pytest.approx([0.8, -0.5, 0.0, 1.0, -1.0, 0.2])
    assert j.buttons[JOY_BUTTON_ENABLE] == 1
    assert j.buttons[JOY_BUTTON_CHANNEL0:] == [1, 0, 0, 1, 0, 1]


def test_rc_lost_by_flag_or_by_a_mapped_channel_without_pulses():
    m = RcMapping()                       # enable 5, speed 3, gain 6
    ok = (1500,) * 6
    assert m.joy(ok) is not None and not m.lost(ok, False)
    assert m.joy(ok, rc_lost_flag=True) is None
    assert m.joy((1500, 1500, 0, 1500, 1500, 1500)) is None
    assert m.joy((0, 1500, 1500, 1500, 1500, 1500)) is not None   # channel 1 is not mapped
    assert m.lost((1500,) * 5, False)


@pytest.mark.parametrize("kw, name", [
    ({"speed_channel": 7}, "speed_channel"), ({"enable_channel": 0}, "enable_channel"),
    ({"gain_channel": 3}, "gain_channel"), ({"min_us": 2000.0}, "max_us"),
    ({"switch_threshold_us": 2500.0}, "switch_threshold_us"), ({"max_us": math.nan}, "max_us"),
    ({"inverted": (9,)}, "inverted"), ({"speed_channel": True}, "speed_channel")])
def test_bad_mapping_names_the_setting(kw, name):
    with pytest.raises(RcMappingError) as e:
        RcMapping(**kw)
    assert e.value.name == name


def _frame(t_us, count, revs, flags=F.INDEX_SEEN, ir=1300, rc=(1500,) * 6, duty_cp=0):
    return p.SensorFrame(t_us=t_us, count=count, revolutions=revs, ir_adc=ir, battery_mv=12345,
                         rc_us=rc, duty_cp=duty_cp, last_cmd_seq=7, flags=flags)


def test_raw_frame_maps_every_field_as_documented_in_sensor_frame():
    s = _frame(99, 1024, -3, flags=F.INDEX_SEEN | F.CONTACT | F.WATCHDOG_TRIPPED, duty_cp=-1250)
    r = raw_frame(s, device_time_us=2 ** 32 + 99, seq=41)
    assert (r.timestamp_us, r.encoder_count, r.revolutions, r.index_seen) == (2 ** 32 + 99, 1024,
                                                                              -3, True)
    assert (r.ir_adc, r.contact, r.battery_mv, r.rc_us) == (1300, True, 12345, (1500,) * 6)
    assert (r.duty_applied, r.watchdog_tripped, r.seq) == (-12.5, True, 41)
    r = raw_frame(_frame(0, 0, 0, flags=0), 0, 0)
    assert not (r.index_seen or r.contact or r.watchdog_tripped)


def test_core_converts_to_si_decimates_rc_and_restarts_velocity_per_session():
    dec = SensorDecoder(counts_per_rev=4096, ir_b=-0.0073, ir_m=152.5)
    core = BridgeCore(dec, RcMapping(), rc_every=2)
    out = [core.process(_frame(10_000 * k, 100 * k, 0), 10_000 * k, k) for k in range(6)]
    # backward difference: 100 counts per 10 ms
    w = 2 * math.pi * 100 / 4096 / 0.01
    assert out[0].reading.omega == 0.0
    assert [o.reading.omega for o in out[1:]] == pytest.approx([w] * 5)
    assert out[3].reading.theta_hat == pytest.approx(2 * math.pi * 300 / 4096)
    assert out[0].reading.ir_distance == pytest.approx(-0.0073 + 152.5 / 1300)   # eq 5.1
    assert [o.joy is not None for o in out] == [True, False, True, False, True, False]
    core.new_session()                    # e.g. after a reconnect: no difference over the gap
    o = core.process(_frame(2_000_000, 4000, 5), 2_000_000, 0)
    assert o.reading.omega == 0.0 and o.joy is not None
    lost = core.process(_frame(2_010_000, 4000, 5, flags=F.INDEX_SEEN | F.RC_LOST),
                        2_010_000, 1)
    assert lost.rc_lost and lost.joy is None and core.rc_lost


def test_device_clock_stamps_the_sample_times_not_the_jittery_arrivals():
    c = DeviceClock(max_drift_ppm=50.0, max_lag_s=1.0)
    base = 5_000_000_000
    # arrivals 0.3 .. 2.3 ms after the sample, in a repeating pattern
    late = [300_000, 2_300_000, 900_000, 1_500_000]
    arrival = [base + 10_000_000 * k + late[k % 4] for k in range(40)]
    stamps = [c.stamp_ns(10_000 * k, arrival[k]) for k in range(40)]
    d = [b - a for a, b in zip(stamps, stamps[1:])]
    # 10 ms apart to within the 50 ppm drift allowance (0.5 us), not the 2 ms arrival jitter
    assert all(abs(x - 10_000_000) <= 1_500 for x in d)
    assert all(s <= t for s, t in zip(stamps, arrival))        # never in the future
    assert stamps[-4] == arrival[-4]                           # the fastest arrivals anchor it
    # a device clock 30 ppm slow is followed (within the 50 ppm allowance)
    c.reset()
    arrival = [base + int(10_000_000 * k * (1 + 3e-5)) + 500_000 for k in range(1000)]
    st = [c.stamp_ns(10_000 * k, arrival[k]) for k in range(1000)]
    assert st[-1] == arrival[-1]
    assert max(b - a for a, b in zip(st, st[1:])) <= 10_000_500
    # the host clock stepped forward by 3 s: re-anchored, counted
    c.reset()
    c.stamp_ns(0, base)
    assert c.stamp_ns(10_000, base + 3_010_000_000) == base + 3_010_000_000
    assert c.reanchors == 1


def test_core_stamps_follow_the_device_and_restart_per_session():
    core = BridgeCore(SensorDecoder(), RcMapping())
    a = core.process(_frame(0, 0, 0), 1_000_000, 0, arrival_ns=7_000_000_000)
    b = core.process(_frame(10_000, 0, 0), 1_010_000, 1, arrival_ns=7_013_000_000)
    assert abs(b.stamp_ns - a.stamp_ns - 10_000_000) <= 500   # not the 13 ms between arrivals
    core.new_session()                 # a rebooted device: its clock starts again
    c = core.process(_frame(0, 0, 0), 0, 0, arrival_ns=9_000_000_000)
    assert c.stamp_ns == 9_000_000_000 and core.process(
        _frame(0, 0, 0), 0, 1).stamp_ns is None
