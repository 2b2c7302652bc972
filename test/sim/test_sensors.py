"""Sensor models: encoder wrap and index, Sharp IR saturation and 60 Hz hold, contact switch,
raw-frame conversions, SimulatedHardware's firmware behaviour."""
import math

import numpy as np
import pytest

from iajr_sim.params import ContactParams, EncoderParams, IrParams, default_config
from iajr_sim.sensor_frame import (RawSensorFrame, SensorDecoder, VelocityEstimator,
                                   encoder_angle, ir_distance, ir_signal)
from iajr_sim.sensors import ContactSwitch, Encoder, IrSensor, SimulatedHardware

TWO_PI = 2 * math.pi
CPR = 4096


def test_encoder_counts_wrap_and_revolutions():
    enc = Encoder(EncoderParams(), delta_theta=0.0, theta0=0.0)     # powered up on the index
    assert enc.sample(0.0) == (0, 0, True)
    step = TWO_PI / CPR
    assert enc.sample(1.5 * step) == (1, 0, True)
    assert enc.sample(TWO_PI - 0.5 * step) == (CPR - 1, 0, True)
    assert enc.sample(TWO_PI + 0.5 * step) == (0, 1, True)          # wraps upwards
    assert enc.sample(3 * TWO_PI + 10.5 * step) == (10, 3, True)
    assert enc.sample(-0.5 * step) == (CPR - 1, -1, True)           # wraps downwards
    assert enc.sample(-TWO_PI - 0.5 * step) == (CPR - 1, -2, True)
    # the published angle is the unwrapped encoder angle, quantised
    for th in np.linspace(-20.0, 20.0, 37):
        c, r, _ = enc.sample(th)
        a = encoder_angle(c, r, CPR)
        assert 0.0 <= th - a < step + 1e-12


def test_encoder_index_and_offset():
    dth = 0.4486
    # power up at theta_hat = 1.0 rad: counter starts at 0, not referenced
    enc = Encoder(EncoderParams(), delta_theta=dth, theta0=1.0 + dth)
    assert enc.sample(1.0 + dth) == (0, 0, False)
    c, r, seen = enc.sample(1.5 + dth)
    assert not seen and c == math.floor(1.5 * CPR / TWO_PI) - math.floor(1.0 * CPR / TWO_PI)
    # turning backwards past theta_hat = 0 (the index): re-referenced, absolute
    c, r, seen = enc.sample(-0.1 + dth)
    assert seen and (c, r) == (math.floor(-0.1 * CPR / TWO_PI) % CPR, -1)
    c, r, seen = enc.sample(2.0 + dth)
    assert (c, r) == (math.floor(2.0 * CPR / TWO_PI), 0)
    # the spinner angle of the thesis: theta = theta_hat + delta_theta (eq 3.2)
    dec = SensorDecoder(delta_theta=dth)
    f = RawSensorFrame(0, c, r, True, 1000, False, 12000)
    assert dec.decode(f).theta == pytest.approx(2.0 + dth, abs=TWO_PI / CPR)


def test_encoder_index_forward_from_power_up():
    enc = Encoder(EncoderParams(), delta_theta=0.0, theta0=5.0)
    assert not enc.sample(6.2)[2]
    c, r, seen = enc.sample(TWO_PI + 0.01)
    assert seen and r == 0 and c == math.floor(0.01 * CPR / TWO_PI)


def _ir(**kw):
    return IrSensor(IrParams(noise_std=0.0, adc_noise_std=0.0, **kw), np.random.default_rng(0))


def test_ir_curve_and_saturation():
    p = IrParams()
    ir = _ir()
    for d in (0.05, 0.1, 0.2, 0.29):
        ir.refresh(ir.next_refresh, d)
        assert ir_distance(ir.read(), p.b, p.m) == pytest.approx(d, rel=0.01)
    # output inversely related to distance
    assert ir.signal_of(0.05) > ir.signal_of(0.10) > ir.signal_of(0.25)
    # saturates outside 4-30 cm
    assert ir.signal_of(0.01) == ir.signal_of(0.04) == pytest.approx(ir_signal(0.04, p.b, p.m))
    assert ir.signal_of(2.0) == ir.signal_of(0.30)
    ir.refresh(ir.next_refresh, 0.0)
    assert ir_distance(ir.read(), p.b, p.m) == pytest.approx(0.04, rel=0.01)
    ir.refresh(ir.next_refresh, 5.0)
    assert ir_distance(ir.read(), p.b, p.m) == pytest.approx(0.30, rel=0.01)
    assert 0 < ir.read() <= 4095


def test_ir_holds_between_60_hz_refreshes():
    """Through SimulatedHardware: a falling robot, frames at 1 kHz; the ADC value only changes
    at the 60 Hz refresh instants."""
    cfg = default_config('basketball')
    cfg = cfg.replace(**{'sensors.ir.noise_std': 0.0, 'sensors.ir.adc_noise_std': 0.0})
    hw = SimulatedHardware(cfg, rate_hz=1000.0, x0=[0.28, 0.0, 0.0, 0.0])
    frames = hw.run(0.2)
    adc = np.array([f.ir_adc for f in frames])
    t = np.array([f.t for f in frames])
    changes = t[1:][np.diff(adc) != 0]
    k = np.round(changes * 60.0)
    assert len(changes) >= 8
    np.testing.assert_allclose(changes, k / 60.0, atol=1.01e-3)   # next 1 ms frame after refresh
    assert hw.ir.n_refresh == pytest.approx(0.2 * 60, abs=1)


def test_ir_noise_is_seeded():
    cfg = default_config('basketball')
    a = [f.ir_adc for f in SimulatedHardware(cfg, seed=7).run(0.5)]
    b = [f.ir_adc for f in SimulatedHardware(cfg, seed=7).run(0.5)]
    c = [f.ir_adc for f in SimulatedHardware(cfg, seed=8).run(0.5)]
    assert a == b and a != c


def test_contact_switch_threshold_and_hysteresis():
    sw = ContactSwitch(ContactParams(threshold=0.002, hysteresis=0.001))
    seq = [0.0, 0.0015, 0.0025, 0.0015, 0.0009, 0.0015]
    assert [sw.sample(c) for c in seq] == [False, False, True, True, False, False]
    ideal = ContactSwitch(ContactParams())
    assert [ideal.sample(c) for c in (-1e-6, 1e-6, 0.0)] == [False, True, False]


def test_contact_switch_follows_the_hybrid_mode():
    hw = SimulatedHardware(default_config('basketball'), x0=[0.3, 0.0, 0.0, 0.0])
    for _ in range(60):
        f = hw.step()
        assert f.contact == (hw.sim.mode == 'contact')


def test_velocity_estimator_backward_difference():
    v = VelocityEstimator()
    assert v.update(0.00, 0.0, reference=True) == 0.0
    assert v.update(0.01, 0.2, reference=True) == pytest.approx(20.0)
    assert v.update(0.01, 0.5, reference=True) == pytest.approx(20.0)     # repeated stamp
    assert v.update(0.02, 5.0, reference=False) == pytest.approx(20.0)    # re-referenced
    assert v.update(0.03, 5.1, reference=False) == pytest.approx(10.0)


def test_watchdog_cuts_the_motor_after_100_ms():
    hw = SimulatedHardware(default_config('fixed_pivot'), x0=[0.0, 0.0])
    hw.command(60.0)
    frames = hw.run(0.3)
    duty = [f.duty_applied for f in frames]
    t = [f.t for f in frames]
    assert all(d == 60.0 for d, tt in zip(duty, t) if tt < 0.1 - 1e-9)
    assert all(d == 0.0 for d, tt in zip(duty, t) if tt >= 0.1 - 1e-9)
    assert frames[-1].watchdog_tripped and not frames[0].watchdog_tripped
    # exactly at 100 ms, not at a frame boundary: compare with an ideal 0.1 s pulse
    from iajr_sim.simulator import Simulator
    s = Simulator(default_config('fixed_pivot'), x0=[0.0, 0.0])
    s.step(0.1, 60.0)
    s.step(0.2, 0.0)
    np.testing.assert_allclose(hw.sim.x, s.x, atol=1e-9)


def test_refused_command_stops_the_motor():
    hw = SimulatedHardware(default_config('fixed_pivot'), x0=[0.0, 0.0])
    assert hw.command(50.0)
    hw.run(0.05)
    assert not hw.command(float('nan'))
    f = hw.step()
    assert f.duty_applied == 0.0 and f.command_fault
    assert hw.command(150.0) and hw.step().duty_applied == 100.0


def test_sampled_loop_through_frames():
    """A simple sampled-data speed loop on the raw frames reaches its set-point."""
    cfg = default_config('fixed_pivot')
    hw = SimulatedHardware(cfg, x0=[0.0, 0.0])
    dec = SensorDecoder.from_config(cfg)
    a2 = cfg.motor.a2

    def ctl(frame):
        r = dec.decode(frame)
        return a2 * 20.0 + 2.0 * (20.0 - r.omega)
    frames = hw.run(4.0, controller=ctl)
    w = [dec.decode(f).omega for f in frames[-50:]]
    assert np.mean(w) == pytest.approx(20.0, rel=0.05)
    assert frames[-1].battery_mv == 11600 and frames[-1].index_seen
