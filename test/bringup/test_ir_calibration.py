"""IR range-finder calibration core (thesis 5.2, eqs 5.1-5.2), ROS-free."""
import dataclasses
import math

import numpy as np
import pytest

import bringup_helpers  # noqa: F401
from iajr_bringup.ir_calibration import (CalibrationError, CalibrationPoint, IrCalibration,
                                         average_signal, parse_length, plot_calibration,
                                         signal_from_range, two_point)
from iajr_sim.params import default_config
from iajr_sim.sensors import IrSensor

TRUE_B, TRUE_M = -0.0095, 160.0       # a sensor that is not the config's nominal one


def sensor_samples(distance, n=300, seed=1, b=TRUE_B, m=TRUE_M, noise=2.0, adc_noise=1.0):
    """Frames at 100 Hz of the simulated Sharp sensor (60 Hz refresh and hold, noise, 12-bit
    rounding) looking at a surface ``distance`` away."""
    ir = dataclasses.replace(default_config('basketball').sensors.ir, b=b, m=m,
                             noise_std=noise, adc_noise_std=adc_noise)
    sensor = IrSensor(ir, np.random.default_rng(seed))
    out = []
    for k in range(1, n + 1):
        t = k * 0.01
        while sensor.next_refresh <= t:
            sensor.refresh(sensor.next_refresh, distance)
        out.append(sensor.read())
    return np.array(out)


def point(distance, **kw):
    s = sensor_samples(distance, **kw)
    return CalibrationPoint(average_signal(s), distance, s)


def test_eq_5_2_inverts_eq_5_1_exactly():
    cal = IrCalibration(TRUE_B, TRUE_M)
    p1 = CalibrationPoint(average_signal([float(cal.signal(0.11))] * 200), 0.11)
    p2 = CalibrationPoint(average_signal([float(cal.signal(0.21))] * 200), 0.21)
    got = two_point(p1, p2)
    assert got.b == pytest.approx(TRUE_B, rel=1e-12)
    assert got.m == pytest.approx(TRUE_M, rel=1e-12)


def test_recovers_a_known_sensor_from_noisy_quantised_samples():
    p1, p2 = point(0.110, seed=3), point(0.212, seed=4)
    cal = two_point(p1, p2)
    assert cal.b == pytest.approx(TRUE_B, rel=0.02)
    assert cal.m == pytest.approx(TRUE_M, rel=0.02)
    # and the fitted curve predicts the distance across the range to ~1 mm
    for d in (0.05, 0.15, 0.28):
        assert float(cal.distance(IrCalibration(TRUE_B, TRUE_M).signal(d))) == \
            pytest.approx(d, abs=1e-3)


def test_order_of_the_points_does_not_matter():
    p1, p2 = point(0.110, seed=3), point(0.212, seed=4)
    a, b = two_point(p1, p2), two_point(p2, p1)
    assert a.b == pytest.approx(b.b, rel=1e-12) and a.m == pytest.approx(b.m, rel=1e-12)


@pytest.mark.parametrize('samples, reason', [
    ([1000.0] * 20, 'too_few_samples'),
    ([1000.0] * 150 + [0.0] * 5, 'no_signal'),
    ([4095.0] * 150, 'saturated'),
    (list(np.random.default_rng(0).normal(1000.0, 60.0, 300)), 'noisy'),
    ([1000.0] * 150 + [math.nan], 'out_of_range'),
])
def test_bad_samples_are_refused_with_their_reason(samples, reason):
    with pytest.raises(CalibrationError) as exc:
        average_signal(samples)
    assert exc.value.reason == reason
    assert str(exc.value)          # a message for the user


def test_noise_limit_is_relative_and_settable():
    s = np.random.default_rng(0).normal(1000.0, 15.0, 300)     # 1.5 %
    assert average_signal(s).std == pytest.approx(15.0, rel=0.15)
    with pytest.raises(CalibrationError, match='noisy'):
        average_signal(s, max_noise=0.01)


def _pt(signal, height):
    return CalibrationPoint(average_signal([signal] * 200), height)


@pytest.mark.parametrize('p1, p2, reason', [
    (_pt(1300.0, 0.11), _pt(1290.0, 0.21), 'equal_signals'),
    (_pt(1300.0, 0.11), _pt(700.0, 0.35), 'height_out_of_range'),
    (_pt(1300.0, 0.03), _pt(700.0, 0.21), 'height_out_of_range'),
    (_pt(1300.0, 0.11), _pt(700.0, 0.12), 'heights_too_close'),
    (_pt(700.0, 0.11), _pt(1300.0, 0.21), 'inconsistent'),
])
def test_degenerate_points_are_refused_with_their_reason(p1, p2, reason):
    with pytest.raises(CalibrationError) as exc:
        two_point(p1, p2)
    assert exc.value.reason == reason


def test_a_fit_the_loader_would_refuse_is_refused():
    # b above the minimum range: eq 5.1 would give negative distances in range
    with pytest.raises(CalibrationError) as exc:
        two_point(_pt(3000.0, 0.10), _pt(2000.0, 0.20))
    assert exc.value.reason == 'invalid_result'
    assert 'min_range' in str(exc.value)


def test_signal_from_range_inverts_the_published_range():
    cal = IrCalibration(-0.0073, 152.5)
    adc = np.array([700, 1000, 1300, 2000])
    rng = -0.0073 + 152.5 / adc
    assert np.allclose(signal_from_range(rng, cal.b, cal.m), adc, rtol=1e-12)
    got = signal_from_range([math.inf, -math.inf, 0.1], cal.b, cal.m)
    assert math.isnan(got[0]) and math.isnan(got[1]) and got[2] > 0


@pytest.mark.parametrize('text, metres', [('11.2', 0.112), ('11.2 cm', 0.112), ('112mm', 0.112),
                                          ('0.112 m', 0.112), (' 9 ', 0.09)])
def test_parse_length(text, metres):
    assert parse_length(text) == pytest.approx(metres)


@pytest.mark.parametrize('text', ['', 'abc', '11 inch', '1,2'])
def test_parse_length_refuses(text):
    with pytest.raises(CalibrationError) as exc:
        parse_length(text)
    assert exc.value.reason == 'bad_length'


def test_plot_writes_a_png(tmp_path):
    p1, p2 = point(0.110, seed=3), point(0.212, seed=4)
    cal = two_point(p1, p2)
    out = plot_calibration([p1, p2], cal, tmp_path / 'cal.png',
                           previous=IrCalibration(-0.0073, 152.5))
    data = open(out, 'rb').read()
    assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 10_000
