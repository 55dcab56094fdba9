"""Accelerometer model: specific force and frames, anti-alias filter, noise, streaming.

Every expectation is analytic (hand-derived rotations, |H| and arg H of the designed filter, the
ramp lag tau(0), sigma = N sqrt(fs/2), step^2/12), never the model's own output.
"""

import math

import numpy as np
import pytest
from scipy import signal
from scipy.spatial.transform import Rotation

from compressor_vib_ros.model import params, schema, sensor

FS = 20000.0
G = 9.80665


def make(seed=0, internal_rate=FS, **overrides):
    return sensor.AccelerometerModel(params.Accelerometer(**overrides), internal_rate, seed)


def feed(model, accel, tilt=None):
    accel = np.asarray(accel, dtype=float)
    return model.process(accel, np.zeros_like(accel) if tilt is None else tilt)


def constant(vec, n):
    return np.tile(np.asarray(vec, dtype=float), (n, 1))


def sine(freq, n, amp=1.0, axis=0):
    accel = np.zeros((n, 3))
    accel[:, axis] = amp * np.sin(2 * np.pi * freq * np.arange(n) / FS)
    return accel


def output_times(model, m):
    return np.arange(m) * model.decimation / FS


def fit_sine(y, t, freq):
    """Amplitude and phase of y ~ A sin(2 pi f t + phi) by least squares."""
    basis = np.column_stack([np.sin(2 * np.pi * freq * t), np.cos(2 * np.pi * freq * t)])
    (p, q), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return math.hypot(p, q), math.atan2(q, p)


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


# ---------------------------------------------------------------- specific force and frames


def test_still_level_sensor_reads_plus_g_exactly():
    y = feed(make(), np.zeros((20001, 3)))
    assert y.shape == (2001, 3)
    assert np.array_equal(y, constant((0.0, 0.0, G), 2001))
    assert np.array_equal(feed(make(gravity=False), np.zeros((100, 3))), np.zeros((10, 3)))


@pytest.mark.parametrize(
    'rpy, expected',
    [
        ((math.pi / 2, 0, 0), (0, G, 0)),  # roll 90: sensor y points up
        ((0, math.pi / 2, 0), (-G, 0, 0)),  # pitch 90: sensor x points down
        ((0, 0, math.pi / 2), (0, 0, G)),  # yaw leaves the vertical alone
        ((math.pi, 0, 0), (0, 0, -G)),  # upside down
    ],
)
def test_rotated_sensor_maps_gravity(rpy, expected):
    y = feed(make(rpy=rpy), np.zeros((200, 3)))
    np.testing.assert_allclose(y, constant(expected, 20), rtol=0, atol=1e-12)


def test_rotated_sensor_maps_any_force_with_fixed_axis_rpy():
    roll, pitch, yaw = 0.3, -0.5, 1.2
    r_s = rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)  # REP 103 fixed-axis X, then Y, then Z
    a = np.array([1.0, -2.0, 3.0])
    expected = r_s.T @ (a + (0, 0, G))
    y = feed(make(rpy=(roll, pitch, yaw)), constant(a, 500))
    np.testing.assert_allclose(y, constant(expected, 50), rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    'tilt, expected',
    [
        ((1e-3, 0, 0), (0, 1e-3 * G, G)),  # rx > 0 tips the housing's y axis up
        ((0, 1e-3, 0), (-1e-3 * G, 0, G)),  # ry > 0 tips the housing's x axis down
        ((0, 0, 1e-3), (0, 0, G)),  # a yaw tilt does not project gravity
    ],
)
def test_housing_tilt_projects_gravity_to_first_order(tilt, expected):
    n = 300
    y = feed(make(), np.zeros((n, 3)), constant(tilt, n))
    np.testing.assert_allclose(y, constant(expected, 30), rtol=0, atol=1e-12)
    exact = Rotation.from_rotvec(tilt).as_matrix().T @ np.array([0, 0, G])
    np.testing.assert_allclose(
        y[-1], exact, rtol=0, atol=1e-6 * G
    )  # error O(tilt^2 g), tilt = 1e-3


def test_tilt_then_sensor_rotation():
    roll, pitch, yaw = 0.0, 0.0, math.pi / 2
    tilt = np.array([2e-3, -1e-3, 0.0])
    f = np.array([0.5, 0.0, G])
    expected = rot_z(yaw).T @ (f - np.cross(tilt, f))
    y = feed(make(rpy=(roll, pitch, yaw)), constant((0.5, 0, 0), 100), constant(tilt, 100))
    np.testing.assert_allclose(y, constant(expected, 10), rtol=0, atol=1e-12)


def test_output_rate_equal_to_internal_rate_passes_samples_through():
    rng = np.random.default_rng(3)
    accel = rng.normal(size=(1000, 3))
    model = make(output_rate=FS)
    assert model.decimation == 1 and model.group_delay_s == 0.0
    np.testing.assert_allclose(feed(model, accel), accel + (0, 0, G), rtol=0, atol=1e-12)


# ---------------------------------------------------------------- anti-alias filter


def response_db(sos, freqs):
    _, h = signal.sosfreqz(sos, worN=freqs, fs=FS)
    return 20 * np.log10(np.abs(h))


@pytest.mark.parametrize(
    'overrides',
    [
        {},
        dict(
            output_rate=4000.0,
            antialias_passband=0.25,
            antialias_stopband=0.5,
            antialias_ripple=0.01,
            antialias_attenuation=80.0,
        ),
    ],
)
def test_filter_meets_its_specification_on_a_dense_grid(overrides):
    spec = params.Accelerometer(**overrides)
    sos = sensor.antialias_sos(spec, FS)
    fo = spec.output_rate
    passband = response_db(sos, np.linspace(0, spec.antialias_passband * fo, 20001))
    stopband = response_db(sos, np.linspace(spec.antialias_stopband * fo, FS / 2, 200001))
    assert passband.max() < 1e-10 and passband.min() >= -spec.antialias_ripple * (1 + 1e-6)
    assert stopband.max() <= -spec.antialias_attenuation * (1 - 1e-6)
    assert abs(np.prod(sos[:, :3].sum(axis=1) / sos[:, 3:].sum(axis=1)) - 1) < 1e-14


def test_default_filter_figures_quoted_in_the_docs():
    sos = make().filter_sos
    assert len(sos) == 5
    assert np.all(np.abs(response_db(sos, np.linspace(0, 400, 4001))) < 1e-7)
    assert response_db(sos, [910.0])[0] == pytest.approx(-3.0, abs=0.05)
    assert make().group_delay_s == pytest.approx(0.712e-3, abs=0.5e-6)


@pytest.mark.parametrize('freq', [58.5, 117.0, 292.5, 800.0])
def test_passband_sine_has_the_designed_gain_and_phase(freq):
    model = make(gravity=False)
    y = feed(model, sine(freq, 20000))
    t = output_times(model, len(y))
    steady = t >= 0.1  # start-up transient gone (< 1e-12)
    amp, phase = fit_sine(y[steady, 0], t[steady], freq)
    _, h = signal.sosfreqz(model.filter_sos, worN=[freq], fs=FS)
    assert amp == pytest.approx(abs(h[0]), rel=1e-9)
    assert phase == pytest.approx(np.angle(h[0]), abs=1e-9)
    assert -0.1 <= 20 * math.log10(amp) <= 1e-9
    if freq <= 400:
        assert abs(20 * math.log10(amp)) < 1e-7
    assert np.abs(y[steady, 1:]).max() == 0.0


@pytest.mark.parametrize('freq', [1200.0, 1500.0, 3700.0, 9900.0])
def test_sine_above_output_nyquist_is_attenuated_at_least_60_db(freq):
    model = make(gravity=False)
    y = feed(model, sine(freq, 10000, amp=100.0))
    steady = output_times(model, len(y)) >= 0.1
    assert np.abs(y[steady, 0]).max() <= 100.0 * 10 ** (-60 / 20)


def test_ramp_comes_out_delayed_by_the_group_delay():
    slope = 50.0  # m/s^2 per second along x
    n = 4000
    model = make(gravity=False)
    accel = np.zeros((n, 3))
    accel[:, 0] = slope * np.arange(n) / FS
    y = feed(model, accel)
    t = output_times(model, len(y))  # output k is internal sample k*D
    steady = t >= 0.1
    np.testing.assert_allclose(
        y[steady, 0], slope * (t[steady] - model.group_delay_s), rtol=0, atol=1e-9
    )


# ---------------------------------------------------------------- streaming, determinism

NOISY = dict(
    noise_density=0.01,
    bias=(0.1, -0.2, 0.3),
    bias_random_walk=0.05,
    resolution=0.01,
    rpy=(0.1, 0.2, -0.3),
)


def random_kinematics(n, seed=7):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 3)), 1e-3 * rng.normal(size=(n, 3))


@pytest.mark.parametrize('resolution', [0.0, 0.01])  # unquantised: no rounding hides a bit
def test_block_invariance_with_random_block_sizes(resolution):
    accel, tilt = random_kinematics(60000)
    noisy = NOISY | {'resolution': resolution}
    whole = make(**noisy).process(accel, tilt)
    rng = np.random.default_rng(11)
    sizes = [0, 1, 0, 1, 3, 9, 11, 0, 16389] + list(rng.integers(0, 40, 300))
    edges = np.cumsum([0] + sizes)
    edges = np.append(edges[edges < len(accel)], len(accel))
    model = make(**noisy)
    parts = [model.process(accel[a:b], tilt[a:b]) for a, b in zip(edges[:-1], edges[1:])]
    assert all(p.shape[1] == 3 for p in parts)
    assert np.array_equal(np.concatenate(parts), whole)
    assert model.samples_emitted == len(whole) == math.ceil(len(accel) / model.decimation)


def library_chain(spec, internal_rate, seed, blocks):
    """The sensor chain written with numpy and ``scipy.signal.sosfilt`` (the model's path before
    its compiled pass): body-frame force, filter the deviation from the first sample (``zi``
    carried), decimate, rotate, bias + random walk + white noise, clip, quantise.
    """
    sos, dec = sensor.antialias_sos(spec, internal_rate), round(internal_rate / spec.output_rate)
    rot = Rotation.from_euler('xyz', spec.rpy).as_matrix()
    sigma = spec.noise_density * math.sqrt(spec.output_rate / 2.0)
    sigma_w = spec.bias_random_walk / math.sqrt(2.0 * spec.output_rate)
    rng, zi, walk, fed, offset = (
        np.random.Generator(np.random.PCG64(seed)),
        None,
        np.zeros(3),
        0,
        0,
    )
    out = []
    for accel, tilt in blocks:
        (fx, fy, fz), (tx, ty, tz) = accel.T.copy(), tilt.T
        fz += G if spec.gravity else 0.0
        body = np.stack(
            [fx - (ty * fz - tz * fy), fy - (tz * fx - tx * fz), fz - (tx * fy - ty * fx)]
        )
        if zi is None:
            offset, zi = body[:, :1].copy(), np.zeros((len(sos), 3, 2))
        filtered, zi = signal.sosfilt(sos, body - offset, axis=-1, zi=zi)
        b = filtered[:, -fed % dec :: dec] + offset
        fed += len(accel)
        x = np.stack([rot[0, i] * b[0] + rot[1, i] * b[1] + rot[2, i] * b[2] for i in range(3)], 1)
        x = x + np.asarray(spec.bias)
        draws = rng.standard_normal((len(x), 6))
        steps = np.cumsum(np.vstack([walk, sigma_w * draws[:, 3:]]), axis=0)
        walk = steps[-1]
        x = np.clip(x + steps[1:] + sigma * draws[:, :3], -spec.range, spec.range)
        if spec.resolution > 0.0:
            top = math.floor(spec.range / spec.resolution * (1.0 + 1e-12))
            x = np.clip(np.rint(x / spec.resolution), -top, top) * spec.resolution
        out.append(x)
    return np.concatenate(out)


@pytest.mark.parametrize('resolution', [0.0, 0.01])
def test_compiled_chain_equals_the_numpy_scipy_chain_bit_for_bit(resolution):
    """The same products and sums in the same order (sosfilt's direct form II transposed), so
    the same doubles: compared exactly, in blocks of odd sizes (the filter state carried), with
    tilt, a rotated sensor, noise, clipping, and unquantised (no rounding hides a bit) or
    quantised.
    """
    spec = params.Accelerometer(**(NOISY | {'resolution': resolution, 'range': 1.5}))
    accel, tilt = random_kinematics(20000)
    accel += (0.0, 0.0, -G)
    edges = [0, 1, 8, 9, 40, 41, 977, 5000, 20000]
    blocks = [(accel[a:b], tilt[a:b]) for a, b in zip(edges[:-1], edges[1:])]
    model = sensor.AccelerometerModel(spec, FS, 3)
    ours = np.concatenate([model.process(a, t) for a, t in blocks])
    assert np.abs(ours).max() == pytest.approx(1.5, abs=1e-9)  # some samples clipped
    assert np.array_equal(ours, library_chain(spec, FS, 3, blocks))


def test_emitted_count_follows_the_internal_index():
    model = make()
    # internal samples 0 | - | 1..9 | 10 | 11..35 | 36..39 | 40: outputs at 0, 10, 20, 30, 40
    assert [len(feed(model, np.zeros((n, 3)))) for n in (0, 1, 9, 1, 25, 4, 1)] == [
        0,
        1,
        0,
        1,
        2,
        0,
        1,
    ]
    assert model.samples_emitted == 5 and model.decimation == 10


def test_same_seed_same_output_other_seed_differs():
    accel, tilt = random_kinematics(5000)
    a = make(seed=5, **NOISY).process(accel, tilt)
    assert np.array_equal(a, make(seed=5, **NOISY).process(accel, tilt))
    assert not np.allclose(a, make(seed=6, **NOISY).process(accel, tilt))


def test_reset_restarts_as_new():
    accel, tilt = random_kinematics(5000)
    model = make(seed=2, **NOISY)
    first = model.process(accel, tilt)
    model.process(accel[::-1], tilt)
    model.reset()
    assert model.samples_emitted == 0
    assert np.array_equal(model.process(accel, tilt), first)


# ---------------------------------------------------------------- noise, bias, range, quantisation


@pytest.mark.parametrize('output_rate', [2000.0, 1000.0])
def test_white_noise_std_follows_the_one_sided_density(output_rate):
    density = 0.02
    model = make(noise_density=density, output_rate=output_rate)
    y = feed(model, np.zeros((200000 * model.decimation, 3)))
    sigma = density * math.sqrt(output_rate / 2)
    np.testing.assert_allclose(y.std(axis=0), sigma, rtol=0.02)
    np.testing.assert_allclose(
        y.mean(axis=0), (0, 0, G), rtol=0, atol=5 * sigma / math.sqrt(len(y))
    )
    lag1 = np.mean((y[1:] - y.mean(0)) * (y[:-1] - y.mean(0)), axis=0) / y.var(axis=0)
    assert np.all(np.abs(lag1) < 0.02)


def test_constant_bias_and_random_walk():
    walk_density, fo = 0.3, 2000.0
    model = make(bias=(0.5, -1.0, 2.0), bias_random_walk=walk_density, output_rate=fo)
    y = feed(model, np.zeros((100000 * model.decimation, 3)))
    assert np.array_equal(
        feed(make(bias=(0.5, -1.0, 2.0)), np.zeros((10, 3)))[0], (0.5, -1.0, G + 2.0)
    )
    steps = np.diff(y, axis=0)
    np.testing.assert_allclose(steps.std(axis=0), walk_density / math.sqrt(2 * fo), rtol=0.02)
    assert np.abs(y[0] - (0.5, -1.0, G + 2.0)).max() < 10 * walk_density / math.sqrt(2 * fo)


def test_clipping_and_quantisation():
    res, full_scale = 0.7, 160.0
    accel = sine(20.0, 20000, amp=300.0)
    reference = feed(make(range=1e5), accel)
    y = feed(make(range=full_scale, resolution=res), accel)
    codes = y / res
    np.testing.assert_allclose(codes, np.rint(codes), rtol=0, atol=1e-9)
    assert np.abs(y).max() <= full_scale
    assert y[:, 0].max() == pytest.approx(math.floor(full_scale / res) * res, abs=1e-9)
    assert y[:, 0].min() == pytest.approx(-math.floor(full_scale / res) * res, abs=1e-9)
    inside = np.abs(reference) < full_scale - res
    assert np.abs(y - reference)[inside].max() <= res / 2 + 1e-9


def test_covariance_matches_a_noise_only_run():
    density, res, fo = 0.01, 0.5, 2000.0
    model = make(noise_density=density, resolution=res, rpy=(0.4, 0.0, 1.0))
    var = density**2 * fo / 2 + res**2 / 12
    cov = model.linear_acceleration_covariance()
    assert len(cov) == 9 and all(isinstance(c, float) for c in cov)
    np.testing.assert_allclose(np.reshape(cov, (3, 3)), np.eye(3) * var, rtol=1e-15, atol=0)
    y = feed(model, np.zeros((200000 * model.decimation, 3)))
    empirical = np.cov(y.T)
    np.testing.assert_allclose(np.diag(empirical), var, rtol=0.02)
    assert np.abs(empirical - np.diag(np.diag(empirical))).max() < 0.02 * var
    assert make().linear_acceleration_covariance() == (0.0,) * 9


# ---------------------------------------------------------------- validation, speed


@pytest.mark.parametrize(
    'accel, tilt, match',
    [
        (np.zeros((5, 2)), np.zeros((5, 2)), r'accel must have shape \(N, 3\)'),
        (np.zeros(3), np.zeros(3), r'accel must have shape \(N, 3\)'),
        (np.zeros((5, 3, 1)), np.zeros((5, 3, 1)), r'accel must have shape'),
        (np.zeros((5, 3)), np.zeros((4, 3)), r'tilt must have the shape of accel'),
        (np.zeros((5, 3)), None, r'tilt must have the shape of accel'),
    ],
)
def test_wrong_shapes_are_rejected(accel, tilt, match):
    with pytest.raises(ValueError, match=match):
        make().process(accel, tilt)


@pytest.mark.parametrize('which, bad', [('accel', np.nan), ('tilt', np.inf), ('accel', -np.inf)])
def test_non_finite_input_is_rejected_and_leaves_the_state_alone(which, bad):
    model = make(**NOISY)
    accel, tilt = random_kinematics(100)
    feed(model, np.zeros((13, 3)))
    broken = {'accel': accel.copy(), 'tilt': tilt.copy()}
    broken[which][42, 1] = bad
    with pytest.raises(ValueError, match=rf'{which} is not finite at row 42 .*internal sample 55'):
        model.process(broken['accel'], broken['tilt'])
    reference = make(**NOISY)
    feed(reference, np.zeros((13, 3)))
    assert np.array_equal(model.process(accel, tilt), reference.process(accel, tilt))


@pytest.mark.parametrize('output_rate', [3000.0, 40000.0, 1999.0])
def test_output_rate_must_divide_the_internal_rate(output_rate):
    with pytest.raises(ValueError, match='integer divisor'):
        make(output_rate=output_rate)


def test_filter_parameters_that_would_alias_into_the_passband_are_refused():
    problems = []
    schema.build(
        params.Accelerometer,
        {'antialias_passband': 0.45, 'antialias_stopband': 0.6},
        's',
        problems,
    )
    assert (
        len(problems) == 1
        and problems[0].startswith('s.antialias_stopband:')
        and 'alias' in problems[0]
    )
