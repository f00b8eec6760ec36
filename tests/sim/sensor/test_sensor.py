"""The sensor model against independent oracles: photon counting by direct spectral integration,
the EMVA 1288 photon-transfer relations, Poisson statistics, and the fixed-pattern maps it documents."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate, stats

from pyrosynth.sim.physics import radiometry as rad
from pyrosynth.sim.physics.constants import C, H
from pyrosynth.sim.physics.spectral import load_band_set
from pyrosynth.sim.sensor.model import DEFECT_DEAD, DEFECT_GOOD, DEFECT_STUCK, SensorModel, _fixed_pattern
from pyrosynth.sim.sensor.presets import SENSOR_PRESETS, sensor_from_table, sensor_preset

NIR = load_band_set("ingaas")
RGB = load_band_set("rgb_raytrix")
SHAPE = (256, 320)


def flat(level: float, shape=SHAPE, bands=NIR) -> np.ndarray:
    return np.full((*shape, len(bands)), level)


def test_photon_count_equals_direct_spectral_integral():
    """μ_e = A t ∫ QE(λ) · π τ L_λ λ / (4 N² h c) dλ, integrated by scipy, for grey and non-grey spectra."""
    s = sensor_preset("ingaas_xeva_like")
    geom = s.pixel_area * s.integration_time * np.pi * s.optics_transmittance / (4 * s.f_number**2)
    spectra = {
        "blackbody 900 K": lambda lam: rad.planck_radiance(lam, 900.0),
        "blackbody 2500 K": lambda lam: rad.planck_radiance(lam, 2500.0),
        "non-grey": lambda lam: rad.planck_radiance(lam, 1500.0) * (0.3 + 0.5 * np.sin(lam * 1e7) ** 2),
    }
    for bands in (NIR, RGB):
        k = s.electrons_per_band_radiance(bands)
        for label, f in spectra.items():
            for b, ch in enumerate(bands.channels):
                w = ch.wavelength
                photons = lambda lam: ch.quantum_efficiency(lam) * f(lam) * lam / (H * C)
                direct = geom * sum(integrate.quad(photons, a, z, epsrel=1e-12)[0] for a, z in zip(w[:-1], w[1:]))
                L_b = sum(
                    integrate.quad(lambda lam: f(lam) * ch(lam), a, z, epsrel=1e-12)[0] for a, z in zip(w[:-1], w[1:])
                )
                # the relation is exact (QE·λ ∝ S); 1e-9 covers scipy's quadrature (epsrel 1e-12 per interval)
                assert k[b] * L_b == pytest.approx(direct, rel=1e-9), (label, ch.name)


def test_same_seed_same_frame_and_fixed_pattern_is_the_same_camera():
    s = sensor_preset("ingaas_xeva_like")
    L = flat(1.0)
    a, b, c = s.expose(L, NIR, rng=5), s.expose(L, NIR, rng=5), s.expose(L, NIR, rng=6)
    assert a.dtype == np.uint32 and a.shape == (*SHAPE, 1)
    np.testing.assert_array_equal(a, b)
    assert np.mean(a != c) > 0.5
    # a fresh object with the same parameters has the same maps; a new fixed_pattern_seed is another camera
    f1 = s.fixed_pattern(SHAPE)
    _fixed_pattern.cache_clear()  # regenerate from the seed, not from the cache
    f2 = s.with_overrides().fixed_pattern(SHAPE)
    assert f2 is not f1
    np.testing.assert_array_equal(f1.defects, f2.defects)
    np.testing.assert_array_equal(f1.dark_current, f2.dark_current)
    f3 = s.with_overrides(fixed_pattern_seed=99).fixed_pattern(SHAPE)
    assert np.mean(f1.defects != f3.defects) > 0
    # changing one parameter keeps the other maps (separate seed streams)
    f4 = s.with_overrides(prnu=0.05, dead_pixel_fraction=0.01).fixed_pattern(SHAPE)
    np.testing.assert_array_equal(f1.dark_current, f4.dark_current)
    np.testing.assert_array_equal(f1.column, f4.column)


def test_shot_noise_is_poisson():
    """Gain 1 DN/e⁻, no read noise, no offset: DN are the electron counts, Poisson(μ) (χ² test)."""
    s = SensorModel(
        pixel_pitch=10e-6, integration_time=1e-3, f_number=2.0, full_well=1e6, read_noise=0.0, gain=1.0, bit_depth=16
    )
    mu = 3.7
    L = flat(mu / s.electrons_per_band_radiance(NIR)[0])
    dn = s.expose(L, NIR, rng=1).ravel()
    assert dn.mean() == pytest.approx(mu, abs=5 * np.sqrt(mu / dn.size))  # 5σ of the sample mean
    ks = np.arange(0, 15)
    observed = np.array([np.sum(dn == k) for k in ks])
    expected = stats.poisson.pmf(ks, mu) * dn.size
    keep = expected > 20
    chi2 = np.sum((observed[keep] - expected[keep]) ** 2 / expected[keep])
    assert chi2 < stats.chi2.ppf(1 - 1e-4, keep.sum() - 1)  # false-failure rate 1e-4


@pytest.mark.parametrize("poisson_threshold", [np.inf, 1000.0], ids=["poisson", "gaussian-above-1000"])
def test_photon_transfer_slope_is_gain_and_intercept_is_dark_noise(poisson_threshold):
    """EMVA 1288: σ²_y = K² (σ_d0² + μ_D t) + 1/12 + K (μ_y − μ_y,dark), from pairs of flat fields."""
    s = sensor_preset("ingaas_xeva_like", integration_time=5e-3, poisson_threshold=poisson_threshold)
    K, t = s.gain, s.integration_time
    fp = s.fixed_pattern(SHAPE)
    good = fp.defects == DEFECT_GOOD
    per_L = s.electrons_per_band_radiance(NIR)[0]
    means, variances = [], []
    for i, frac in enumerate(np.linspace(0.0, 0.8, 12)):
        L = flat(frac * s.full_well / per_L)
        a = s.expose(L, NIR, rng=2 * i)[..., 0].astype(float)
        b = s.expose(L, NIR, rng=2 * i + 1)[..., 0].astype(float)
        means.append(0.5 * (a[good].mean() + b[good].mean()))
        variances.append(np.var(a[good] - b[good]) / 2)  # the difference cancels every fixed pattern
    means, variances = np.array(means), np.array(variances)
    slope, intercept = np.polyfit(means - means[0], variances, 1)
    # the bound is 2 %; the variance estimate of 8e4 pixels has 0.5 % rms per point
    assert slope == pytest.approx(K, rel=0.02)
    mean_dark = fp.dark_current[good].mean()
    expected_dark_var = K**2 * (s.read_noise**2 + mean_dark * t) + 1 / 12
    assert variances[0] == pytest.approx(expected_dark_var, rel=0.02)  # 0.5 % rms estimate, 4σ
    assert intercept == pytest.approx(expected_dark_var, rel=0.03)  # fit intercept: ~0.7 % rms
    # the mean signal is exactly K μ_e (PRNU has mean 1 over the good pixels within 0.02 %)
    expected_mean = K * 0.8 * s.full_well * fp.prnu[good].mean()
    assert means[-1] - means[0] == pytest.approx(expected_mean, rel=1e-3)


def test_dark_frames_grow_linearly_at_the_configured_dark_current():
    s = sensor_preset("ingaas_xeva_like")
    fp = s.fixed_pattern(SHAPE)
    good = fp.defects == DEFECT_GOOD
    # the DSNU map's mean is the configured dark current within its sampling error (Gamma rms / √N)
    sem = s.dark_current_nonuniformity / np.sqrt(good.size)
    assert fp.dark_current.mean() == pytest.approx(s.dark_current, abs=5 * sem)
    assert fp.dark_current.std() == pytest.approx(s.dark_current_nonuniformity, rel=0.03)
    times = np.array([1e-3, 5e-3, 1e-2, 2e-2, 4e-2])
    dark = np.zeros((*SHAPE, 1))
    means, variances = [], []
    for i, t in enumerate(times):
        st = s.with_overrides(integration_time=t)
        a = st.expose(dark, NIR, rng=10 + i)[..., 0].astype(float)
        b = st.expose(dark, NIR, rng=50 + i)[..., 0].astype(float)
        # subtract the striping offsets, known from the configured amplitude and the column pattern
        stripes = s.gain * st.striping_amplitude() * fp.column
        means.append(((a + b) / 2 - stripes)[good].mean())
        variances.append(np.var((a - b)[good]) / 2)
    slope, intercept = np.polyfit(times, means, 1)
    # 0.5 %: temporal noise averages to ~0.1 DN over 8e4 pixels; slope K·μ_D = 1.9e4 DN/s
    assert slope == pytest.approx(s.gain * fp.dark_current[good].mean(), rel=0.005)
    assert intercept == pytest.approx(s.offset, abs=0.5)
    vslope, vint = np.polyfit(times, variances, 1)
    # shot noise of the dark charge: dσ²/dt = K² μ_D, intercept K² σ_d0² + 1/12 (rel. 0.5 % per point)
    assert vslope == pytest.approx(s.gain**2 * fp.dark_current[good].mean(), rel=0.1)
    assert vint == pytest.approx(s.gain**2 * s.read_noise**2 + 1 / 12, rel=0.02)


def test_column_striping_amplitude_grows_with_integration_time_as_configured():
    s = sensor_preset("ingaas_xeva_like")
    fp = s.fixed_pattern(SHAPE)
    dark = np.zeros((*SHAPE, 1))
    amplitudes = []
    times = np.array([1e-3, 5e-3, 1e-2, 2e-2])
    for t in times:
        st = s.with_overrides(integration_time=t)
        frames = np.stack([st.expose(dark, NIR, rng=int(1e6 * t) + k)[..., 0] for k in range(4)]).astype(float)
        frames[:, fp.defects != DEFECT_GOOD] = np.nan  # stuck pixels would dominate their column
        col = np.nanmean(frames, axis=(0, 1))  # column means: striping + averaged temporal noise + averaged DSNU
        # regression on the column pattern isolates the striping; the rest is uncorrelated with it
        amplitudes.append(np.polyfit(fp.column, col, 1)[0] / s.gain)
    amplitudes = np.array(amplitudes)
    expected = s.striping_offset + s.striping_rate * times
    # residual noise on a column mean ≤ 7 e⁻ at 20 ms (DSNU t / √rows dominates); over 320 columns
    # the regression slope has σ ≤ 0.4 e⁻: 2 e⁻ is 5σ
    np.testing.assert_allclose(amplitudes, expected, atol=2.0)
    assert np.all(np.diff(amplitudes) > 0)


def test_defect_map_is_reproducible_and_is_what_raw_frames_show():
    s = sensor_preset("ingaas_xeva_like", dead_pixel_fraction=0.01, stuck_pixel_fraction=0.005)
    fp = s.fixed_pattern(SHAPE)
    n = SHAPE[0] * SHAPE[1]
    assert np.sum(fp.defects == DEFECT_DEAD) == round(0.01 * n)
    assert np.sum(fp.defects == DEFECT_STUCK) == round(0.005 * n)
    _fixed_pattern.cache_clear()  # regenerate from the seed, not from the cache
    again = s.with_overrides().fixed_pattern(SHAPE)
    assert again is not fp
    np.testing.assert_array_equal(fp.defects, again.defects)
    np.testing.assert_array_equal(fp.stuck_level, again.stuck_level)
    # the stereo-NIR paper's detection (§4.1): variance over frames of varying intensity
    per_L = s.electrons_per_band_radiance(NIR)[0]
    series = np.stack(
        [s.expose(flat(f * s.full_well / per_L), NIR, rng=i)[..., 0] for i, f in enumerate(np.linspace(0.05, 0.9, 8))]
    ).astype(float)
    frozen = series.var(axis=0) == 0
    np.testing.assert_array_equal(frozen, fp.defects != DEFECT_GOOD)
    dead = fp.defects == DEFECT_DEAD
    assert np.all(series[:, dead] == round(s.offset))
    stuck = fp.defects == DEFECT_STUCK
    assert np.all(series[:, stuck] == fp.stuck_level[stuck][None, :])


@pytest.mark.parametrize("gain, bits", [(0.38, 14), (5.0, 12), (1000.0, 16)])
def test_saturation_clips_at_full_well_or_adc_max_and_never_wraps(gain, bits):
    s = sensor_preset(
        "ingaas_xeva_like",
        gain=gain,
        bit_depth=bits,
        dead_pixel_fraction=0,
        stuck_pixel_fraction=0,
        striping_offset=0.0,
        striping_rate=0.0,
    )
    per_L = s.electrons_per_band_radiance(NIR)[0]
    for level in (3.0 * s.full_well / per_L, 1e30):
        dn = s.expose(flat(level, (64, 64)), NIR, rng=3)[..., 0].astype(float)
        well_dn = s.offset + gain * s.full_well
        if well_dn + 6 * gain * s.read_noise < s.adc_max:  # full well reached first
            # saturated charge = full well exactly; what remains is read noise
            assert dn.mean() == pytest.approx(well_dn, abs=5 * gain * s.read_noise / 64 + 0.5)
            assert dn.std() == pytest.approx(gain * s.read_noise, rel=0.1)
        else:  # the ADC clips first: every pixel reads its maximum, nothing wraps round to small values
            assert np.all(dn == s.adc_max)
        assert dn.max() <= s.adc_max


def test_bayer_mosaic_rggb_sites():
    s = sensor_preset(
        "cmos_rgb_plenoptic",
        dead_pixel_fraction=0,
        stuck_pixel_fraction=0,
        read_noise=0.0,
        dark_current=0.0,
        dark_current_nonuniformity=0.0,
        prnu=0.0,
    )
    k = s.electrons_per_band_radiance(RGB)
    L = np.zeros((7, 9, 3))
    L[..., 0] = 5000 / k[0]  # R only
    L[..., 2] = 12000 / k[2]  # B only
    dn = s.expose(L, RGB, rng=0).astype(float) - s.offset
    assert dn.shape == (7, 9)
    assert np.all(dn[1::2, 0::2] == 0) and np.all(dn[0::2, 1::2] == 0)  # green sites see nothing
    # R and B sites: Poisson means 5000 and 12000 e⁻ at K = 0.2 DN/e⁻ (5σ of the site mean)
    assert dn[0::2, 0::2].mean() == pytest.approx(0.2 * 5000, abs=5 * 0.2 * np.sqrt(5000 / 20))
    assert dn[1::2, 1::2].mean() == pytest.approx(0.2 * 12000, abs=5 * 0.2 * np.sqrt(12000 / 12))


@pytest.mark.parametrize("response", ["gamma", "knee"])
def test_nonlinear_response(response):
    kw = dict(gamma=0.6) if response == "gamma" else dict(knee_dn=4000.0, knee_slope=0.25)
    s = sensor_preset(
        "ingaas_xeva_like",
        response=response,
        read_noise=0.0,
        prnu=0.0,
        dark_current=0.0,
        dark_current_nonuniformity=0.0,
        striping_offset=0.0,
        striping_rate=0.0,
        dead_pixel_fraction=0.0,
        stuck_pixel_fraction=0.0,
        **kw,
    )
    per_L = s.electrons_per_band_radiance(NIR)[0]
    fs = s.adc_max - s.offset
    for e in (2000.0, 10000.0, 30000.0):
        dn = s.expose(flat(e / per_L, (64, 64)), NIR, rng=1)[..., 0].astype(float) - s.offset
        x = s.gain * e
        y = fs * (x / fs) ** 0.6 if response == "gamma" else (x if x <= 4000 else 4000 + 0.25 * (x - 4000))
        dy = y * 0.6 / x if response == "gamma" else (1.0 if x <= 4000 else 0.25)  # local slope dy/dx
        # shot noise σ_x = K √e, averaged over 4096 pixels; +0.5 DN rounding bias bound
        assert dn.mean() == pytest.approx(y, abs=5 * dy * s.gain * np.sqrt(e) / 64 + 0.5)


@pytest.mark.parametrize(
    "bad, message",
    [
        (dict(gain=-1.0), "gain must be > 0 DN/e-"),
        (dict(bit_depth=0), "bit_depth must be an integer within [1, 24]"),
        (dict(dead_pixel_fraction=1.5), "dead_pixel_fraction must be within [0, 1]"),
        (dict(dead_pixel_fraction=0.6, stuck_pixel_fraction=0.6), "dead_pixel_fraction + stuck_pixel_fraction"),
        (dict(integration_time=20.0), "milliseconds passed"),
        (dict(pixel_pitch=30.0), "micrometres passed"),
        (dict(full_well=0.0), "full_well must be > 0 e-"),
        (dict(offset=1e9), "offset must be within"),
        (dict(bayer="GRBG"), "bayer must be one of"),
    ],
)
def test_bad_parameters_name_the_parameter(bad, message):
    with pytest.raises(ValueError, match=None) as info:
        sensor_preset("ingaas_xeva_like", **bad)
    assert message in str(info.value)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf, -1e-3], ids=["nan", "inf", "-inf", "negative"])
def test_expose_refuses_radiance_that_is_not_finite_and_non_negative(value):
    s, bands = sensor_preset("ingaas_xeva_like"), NIR
    L = np.ones((4, 6, len(bands)), np.float32)
    L[2, 3, -1] = value  # one bad value anywhere is enough
    with pytest.raises(ValueError, match=r"radiance must be finite and >= 0 W m\^-2 sr\^-1"):
        s.expose(L, bands, rng=0)
    L[2, 3, -1] = 0.0  # zero radiance is a valid (dark) pixel
    assert s.expose(L, bands, rng=0).shape == L.shape


def test_expose_refuses_a_non_numeric_radiance_array():
    s, bands = sensor_preset("ingaas_xeva_like"), NIR
    L = np.ones((4, 6, len(bands)), object)
    L[0, 0, 0] = np.nan  # an object array's minimum depends on the order: it must not reach the checks at all
    with pytest.raises(TypeError, match="radiance must be a numeric array"):
        s.expose(L, bands, rng=0)


def test_sensor_table_forms():
    assert sensor_from_table("ingaas_xeva_like", "camera 'x'").gain == SENSOR_PRESETS["ingaas_xeva_like"]["gain"]
    s = sensor_from_table({"preset": "cmos_rgb_plenoptic", "integration_time": 1e-3}, "camera 'x'")
    assert s.integration_time == 1e-3 and s.bayer == "RGGB"
    with pytest.raises(ValueError, match="unknown key"):
        sensor_from_table({"preset": "ingaas_xeva_like", "gian": 1.0}, "camera 'x'")
    with pytest.raises(ValueError, match="missing key"):
        sensor_from_table({"gain": 1.0}, "camera 'x'")
    with pytest.raises(ValueError, match="unknown sensor preset"):
        sensor_from_table("xeva", "camera 'x'")


def test_temporal_noise_off_gives_the_rounded_mean():
    """With temporal_noise = false a frame is the mean charge through gain, offset and ADC rounding."""
    from pyrosynth.sim.physics.spectral import load_band_set
    from pyrosynth.sim.sensor.presets import sensor_preset

    s = sensor_preset("ingaas_xeva_like").with_overrides(
        temporal_noise=False,
        prnu=0.0,
        dark_current=0.0,
        dark_current_nonuniformity=0.0,
        dead_pixel_fraction=0.0,
        stuck_pixel_fraction=0.0,
        striping_offset=0.0,
        striping_rate=0.0,
    )
    bands = load_band_set("ingaas")
    L = np.full((6, 7, 1), 40.0)
    a = s.expose(L, bands, rng=1)
    b = s.expose(L, bands, rng=2)
    assert np.array_equal(a, b)  # no randomness left
    mean_e = s.mean_electrons(L, bands)
    np.testing.assert_array_equal(
        a, np.clip(np.rint(np.minimum(mean_e, s.full_well) * s.gain + s.offset), 0, s.adc_max)
    )
