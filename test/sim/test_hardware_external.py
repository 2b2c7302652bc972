"""SimulatedHardware with an external firmware (the emulated Due's mode) and the encoder's
quadrature-decoder view: raw counter since power-up, index pulses, latched index position."""
import math

import numpy as np
import pytest

from iajr_sim.params import EncoderParams, default_config
from iajr_sim.sensors import Encoder, SimulatedHardware

TWO_PI = 2 * math.pi


def _angle(counts, cpr=100):
    """True angle at the middle of count ``counts`` (no ambiguity at count edges)."""
    return TWO_PI * (counts + 0.5) / cpr


def test_quadrature_counts_index_pulses_both_ways_and_latches_the_last():
    enc = Encoder(EncoderParams(counts_per_rev=100), delta_theta=0.0, theta0=_angle(-5))
    assert enc.quadrature(_angle(-5)) == (0, 0, 0)             # power-up: counter 0, no index
    pos, n, at = enc.quadrature(_angle(15))                    # -5 -> 15 crosses the index at 0
    assert (pos, n, at) == (20, 1, 5)                          # latched at counter 5 = angle 0
    pos, n, at = enc.quadrature(_angle(250))                   # crosses 100 and 200
    assert (pos, n, at) == (255, 3, 205)
    pos, n, at = enc.quadrature(_angle(-50))                   # back over 200, 100, 0
    assert (pos, n, at) == (-45, 6, 5)


def test_quadrature_on_the_index_at_power_up_counts_it_seen():
    enc = Encoder(EncoderParams(counts_per_rev=100), delta_theta=0.3, theta0=0.3)
    assert enc.index_seen
    assert enc.quadrature(0.3) == (0, 1, 0)


@pytest.mark.parametrize('theta0', [0.0, 1.234, -4.0])
def test_firmware_style_referencing_of_the_quadrature_view_gives_sample(theta0):
    """What the firmware core does with the quadrature view (first index pulse = reference,
    docs/protocol.md s. 8; here in its simplest form, the exact core is checked against this in
    test/hw_bridge) reproduces the count and revolutions of sample()."""
    cpr = 4096
    dth = 0.4486
    a = Encoder(EncoderParams(), delta_theta=dth, theta0=theta0 + dth)
    b = Encoder(EncoderParams(), delta_theta=dth, theta0=theta0 + dth)
    ref = None
    seen_index = 0
    for k in range(600):
        th = theta0 + dth + 4.0 * math.sin(0.03 * k) + 0.01 * k
        c, r, idx = a.sample(th)
        pos, n, at = b.quadrature(th)
        if n and ref is None:
            ref = at
        rel = pos - (ref if ref is not None else 0)
        assert (rel % cpr, rel // cpr, ref is not None) == (c, r, idx)
        seen_index = n
    assert seen_index > 3


def test_external_firmware_holds_the_driven_duty_without_a_watchdog():
    cfg = default_config('basketball')
    hw = SimulatedHardware(cfg, external_firmware=True)
    with pytest.raises(RuntimeError, match='drive'):
        hw.command(10.0)
    for bad in (math.nan, math.inf, 100.5):
        with pytest.raises(ValueError):
            hw.drive(bad)
    hw.drive(40.0)
    hw.advance_to(0.5)                       # 5 x the mirror's watchdog time
    assert hw.applied_duty() == 40.0 and hw.t == pytest.approx(0.5)
    f = hw.frame()
    assert f.duty_applied == 40.0 and not f.watchdog_tripped
    assert hw.sim.ground_truth()['spinner_velocity'] > 5.0


def test_external_firmware_run_equals_the_mirror_run_for_the_same_held_duty():
    cfg = default_config('basketball')
    mirror = SimulatedHardware(cfg)
    ext = SimulatedHardware(cfg, external_firmware=True)
    duties = 60.0 * np.sin(np.arange(80) * 0.2)
    for k, d in enumerate(duties):
        mirror.command(d)
        fm = mirror.step()
        ext.drive(d)
        ext.advance_to((k + 1) * 0.01)
        inp = ext.device_inputs()
        assert ext.sim.x == pytest.approx(mirror.sim.x, rel=1e-12, abs=1e-12)
        assert inp.ir_adc == fm.ir_adc and inp.contact == fm.contact
        assert inp.battery_mv == fm.battery_mv == 12600


def test_reset_encoder_restarts_the_counter_unreferenced():
    cfg = default_config('basketball')
    hw = SimulatedHardware(cfg, external_firmware=True)
    hw.drive(60.0)
    hw.advance_to(1.0)
    assert hw.device_inputs().index_count > 0
    hw.reset_encoder()
    pos, n, at, *_ = hw.device_inputs()
    assert (pos, n) == (0, 0) and not hw.encoder.index_seen
