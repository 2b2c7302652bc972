"""Parameter files and validation (issue 3: 'Parameters from YAML, validated with errors that
name the bad field')."""
import math

import pytest
import yaml

from iajr_sim.params import (ROBOTS, VARIANTS, ParameterError, apply_variant,
                             config_from_parameters, config_to_parameters, default_config,
                             default_parameters, load_config, parameter_specs,
                             parameters_from_yaml)


@pytest.mark.parametrize('robot', ROBOTS)
def test_config_files_load_and_hold_appendix_values(config_dir, robot):
    cfg = load_config(config_dir / f'{robot}.yaml')
    assert cfg.robot == robot
    ref = default_config(robot)
    # physical sections are the Appendix A values
    assert cfg.spinner == ref.spinner
    assert cfg.motor == ref.motor
    assert cfg.body == ref.body
    assert cfg.g == 9.81


def test_appendix_values_spot_check(config_dir):
    bb = load_config(config_dir / 'basketball.yaml')
    assert (bb.spinner.m_p, bb.spinner.l_p, bb.body.k, bb.body.S_f) == (0.4, 0.08, 1182.0, 0.125)
    assert (bb.motor.eta, bb.motor.R_g, bb.motor.V_b) == (0.625, 35.0, 12.6)
    tp = load_config(config_dir / 'tapping.yaml')
    assert (tp.body.l_m, tp.body.h_m, tp.body.h_p, tp.body.mu_s) == (0.3048, 0.00296, 0.10759, 0.3)
    assert tp.spinner.delta_theta == pytest.approx(0.448571429)


def _leaves(node, prefix=''):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, f'{prefix}{k}.')
    else:
        yield prefix[:-1], node


@pytest.mark.parametrize('robot', ROBOTS)
def test_yaml_floats_have_a_decimal_point(config_dir, robot):
    """ROS types parameters from YAML: a double written as ``1182`` would become an integer."""
    doc = yaml.safe_load((config_dir / f'{robot}.yaml').read_text())
    params = doc['/**']['ros__parameters']
    types = {s.name: s.type for s in parameter_specs(robot)}
    for name, value in _leaves(params):
        if name not in types:
            continue                      # other sections (nodes) are not ours
        want = {'double': float, 'integer': int, 'string': str, 'bool': bool}[types[name]]
        assert type(value) is want, f'{name}: {value!r} should be {types[name]}'


def test_specs_cover_every_parameter_and_roundtrip():
    for robot in ROBOTS:
        specs = parameter_specs(robot)
        flat = {s.name: s.default for s in specs}
        cfg = config_from_parameters(flat)
        assert cfg == default_config(robot)
        back = config_to_parameters(cfg)
        assert set(back) <= set(flat)
        assert all(s.description for s in specs if s.name != 'variant')


def _bad(robot, **changes):
    flat = default_parameters(robot)
    for k, v in changes.items():
        key = k.replace('__', '.')
        if v is KeyError:
            del flat[key]
        else:
            flat[key] = v
    with pytest.raises(ParameterError) as exc:
        config_from_parameters(flat)
    return exc.value


@pytest.mark.parametrize('field, value, words', [
    ('spinner.m_p', KeyError, 'missing'),
    ('spinner.m_p', -0.4, '> 0'),
    ('spinner.m_p', 0.0, '> 0'),
    ('body.m_m', math.nan, 'finite'),
    ('body.k', 'stiff', 'number'),
    ('body.k', True, 'number'),
    ('body.b', -1.0, '>= 0'),
    ('motor.eta', 1.5, '(0, 1]'),
    ('motor.T_s', math.inf, 'finite'),
    ('sensors.encoder.counts_per_rev', 4096.5, 'integer'),
    ('sensors.ir.max_range', 0.01, 'min_range'),
    ('body.spring_tension', 'sticky', 'one of'),
    ('body.kk', 1.0, 'unknown'),
    ('sensors.sonar.x', 1.0, 'unknown'),
])
def test_bad_parameters_name_the_field(field, value, words):
    err = _bad('basketball', **{field.replace('.', '__'): value})
    assert err.field == field
    assert field in str(err) and words in str(err)


def test_tapping_specific_validation():
    err = _bad('tapping', body__mu_k=0.5)
    assert err.field == 'body.mu_k' and 'mu_s' in str(err)
    err = _bad('tapping', body__friction_load='everywhere')
    assert err.field == 'body.friction_load'


def test_robot_and_body_checks():
    flat = default_parameters('basketball')
    flat['robot'] = 'hexapod'
    with pytest.raises(ParameterError, match="'robot'"):
        config_from_parameters(flat)
    flat = default_parameters('fixed_pivot')
    flat['body.k'] = 1.0
    with pytest.raises(ParameterError, match='body.k'):
        config_from_parameters(flat)


def test_other_nodes_sections_are_ignored(tmp_path):
    text = (pytest.importorskip('pathlib').Path(__file__).parents[2] / 'config' /
            'basketball.yaml').read_text()
    text = text.replace('    robot: basketball',
                        '    sim_node:\n      rate_hz: 100.0\n    control_node:\n'
                        '      gain: 0.5\n    robot: basketball')
    text += 'sim_node:\n  ros__parameters:\n    use_sim_time: true\n'
    p = tmp_path / 'bb.yaml'
    p.write_text(text)
    assert load_config(p) == default_config('basketball')
    # a node's own section is merged over /** when asked for
    flat = parameters_from_yaml(text, node='sim_node')
    assert flat['use_sim_time'] is True and flat['robot'] == 'basketball'


def test_file_errors_are_parameter_errors(tmp_path):
    with pytest.raises(ParameterError, match='cannot read'):
        load_config(tmp_path / 'nope.yaml')
    p = tmp_path / 'x.yaml'
    p.write_text('just: [a, list')
    with pytest.raises(ParameterError, match='not valid YAML'):
        load_config(p)
    p.write_text('robot: basketball\n')
    with pytest.raises(ParameterError, match='ros__parameters'):
        load_config(p)
    p.write_text('/**:\n  ros__parameters:\n    robot: basketball\n    g: 9.81\n')
    with pytest.raises(ParameterError, match='spinner.m_p'):
        load_config(p)


def test_variants():
    cfg = default_config('tapping')
    v = apply_variant(cfg, 'thesis_ch2')
    assert (v.body.h_m, v.body.h_p) == (cfg.body.h_p, cfg.body.h_m)
    assert v.variant == 'thesis_ch2' and cfg.variant == ''
    flat = default_parameters('tapping')
    flat['variant'] = 'thesis_ch2'
    assert config_from_parameters(flat).body.h_m == 0.10759
    with pytest.raises(ParameterError, match='variant'):
        apply_variant(default_config('basketball'), 'thesis_ch2')
    assert set(VARIANTS) == {'tapping'}


def test_derived_motor_constants():
    m = default_config('tapping').motor
    assert m.C1 == pytest.approx(0.8 * 5.8 / 4921.828491)
    assert m.C2 == pytest.approx(11.6 * 41.46902303 / 100.0)
    # thesis 6.1: a2 = 1.165 %/(rad/s) at 12 V
    m12 = default_config('tapping').replace(**{'motor.V_b': 12.0}).motor
    assert m12.a2 == pytest.approx(1.165, abs=1e-3)
