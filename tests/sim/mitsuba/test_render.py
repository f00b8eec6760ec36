"""The thermal emitter, Kirchhoff BSDF, emissive grid and integrator against closed forms.

Oracles: Planck band integrals by scipy quadrature, Kirchhoff's isothermal enclosure,
Beer–Lambert for uniform volumes, Fresnel emissivity, and Mitsuba's own ``path``
integrator with ``specfilm`` as an independent transport implementation.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import integrate

from pyrosynth.scenes.material_tables import material_from_dict
from pyrosynth.sim.physics import radiometry as rad
from pyrosynth.sim.physics.emissivity import directional_emissivity
from pyrosynth.sim.physics.spectral import SpectralQuadrature, load_band_set


def quad_band(f, response):
    """∫ f(λ) S(λ) dλ by adaptive quadrature on each interval of the piecewise-linear response."""
    g = lambda lam: f(lam) * np.interp(lam, response.wavelength, response.response)
    w = response.wavelength
    return sum(integrate.quad(g, a, b, epsrel=1e-11)[0] for a, b in zip(w[:-1], w[1:]))


def render(mi, scene_dict, band_set="ingaas", spp=1, seed=0, nodes=8, jitter=True):
    from pyrosynth.sim.mitsuba.render import render_bands

    scene = mi.load_dict(scene_dict)
    bands = load_band_set(band_set)
    quad = SpectralQuadrature(bands=bands, nodes_per_band=nodes)
    return render_bands(scene, quad, spp=spp, seed=seed, jitter=jitter), bands


def ortho(mi, origin, target, up=(0, 0, 1), half_width=1e-3, res=(8, 8)):
    return {
        "type": "orthographic",
        "to_world": mi.ScalarTransform4f()
        .look_at(origin=list(origin), target=list(target), up=list(up))
        .scale([half_width, half_width, 1.0]),
        "film": {"type": "hdrfilm", "width": res[0], "height": res[1]},
    }


def thermal_shape(shape_type, material, T, **extra):
    m = json.dumps(material)
    return {
        "type": shape_type,
        "emitter": {"type": "thermal", "material": m, "temperature": T},
        "bsdf": {"type": "kirchhoff", "material": m},
        **extra,
    }


def test_blackbody_plate_preset_matches_quadrature(tmp_path):
    """The preset renders in both band sets; image means equal scipy's Planck × response within 0.1 %."""
    from pyrosynth.sim.io.exr import read_exr
    from pyrosynth.sim.mitsuba.scene import load_scene
    from pyrosynth.validation.jobs.render import render_scene

    scene = load_scene("scenes/presets/blackbody_plate.toml").with_overrides(resolution_scale=0.25)
    out = render_scene(scene, tmp_path / "bb")
    for cam in scene.cameras:
        channels, meta = read_exr(out[cam.name])
        assert meta["unit"] == "W m^-2 sr^-1" and meta["channels"] == list(cam.bands.names)
        for ch in cam.bands.channels:
            exact = quad_band(lambda lam: rad.planck_radiance(lam, 1000.0), ch)
            # the issue's bound is 0.1 %; quadrature nodes (8/band) and float32 give ~1e-6
            assert channels[ch.name].mean() == pytest.approx(exact, rel=1e-3)
            assert np.ptp(channels[ch.name]) <= 1e-5 * exact


@pytest.mark.parametrize(
    "material, depth, rtol_sigma",
    [
        ({"type": "grey", "emissivity": 0.3}, -1, "mc"),
        (
            {
                "type": "tabulated",
                "wavelength_nm": [800, 1800],
                "angle_deg": [0, 60, 89],
                "emissivity": [[0.5, 0.4, 0.2], [0.6, 0.5, 0.3]],
            },
            -1,
            "mc",
        ),
        ({"type": "conductor", "nk": "Fe"}, 400, 1e-5),
        ({"type": "conductor", "nk": "Ag"}, 4000, 1e-4),
        ({"type": "dielectric", "n": 1.5}, 60, 1e-5),
    ],
    ids=["grey0.3", "tabulated", "Fe", "Ag", "dielectric"],
)
def test_isothermal_enclosure_shows_blackbody(mi, material, depth, rtol_sigma):
    """Kirchhoff: inside a closed isothermal cavity the radiance is B(T) whatever the walls are."""
    T = 900.0
    integ = {"type": "thermal_transfer", "max_depth": depth, "rr_depth": 5 if depth == -1 else depth}
    scene = {
        "type": "scene",
        "integrator": integ,
        "sensor": {
            "type": "perspective",
            "fov": 70,
            "to_world": mi.ScalarTransform4f().look_at(origin=[0.1, 0.2, 0.3], target=[1, 0.5, 0], up=[0, 0, 1]),
            "film": {"type": "hdrfilm", "width": 24, "height": 24},
        },
        "box": thermal_shape("cube", material, T),
    }
    img, bands = render(mi, scene, spp=16 if rtol_sigma == "mc" else 1, seed=3)
    exact = float(bands["NIR"].band_radiance(T))
    if rtol_sigma == "mc":
        sigma = img.std() / np.sqrt(img.size)
        assert abs(img.mean() - exact) < 5 * sigma + 1e-5 * exact  # 5σ Monte Carlo + float32
        assert sigma < 0.01 * exact
    else:
        # specular cavities are deterministic: the only error is the truncated series ρ^depth and float32
        np.testing.assert_allclose(img, exact, rtol=rtol_sigma)


@pytest.mark.parametrize("tau", [0.01, 0.1, 1.0, 5.0])
@pytest.mark.parametrize("geometry", ["sphere", "box"])
@pytest.mark.parametrize("gridded", [False, True])
def test_uniform_volume_beer_lambert(mi, tau, geometry, gridded):
    """L = B(T)(1 − e^(−κℓ)) along a diameter (sphere) or through a slab (box), within 0.5 %."""
    r = 0.05
    kappa = tau / (2 * r)
    absorption = mi.TensorXf(np.full((6, 6, 6, 1), kappa, np.float32)) if gridded else kappa
    grid = {
        "type": "emissive_grid",
        "geometry": geometry,
        "temperature": 1500.0,
        "absorption": absorption,
        "to_world": mi.ScalarTransform4f().translate([-r, -r, -r]).scale(2 * r),
    }
    scene = {
        "type": "scene",
        "integrator": {"type": "thermal_transfer", "max_depth": 1, "gas": grid},
        "sensor": ortho(mi, (0, 0, 1), (0, 0, 0), up=(0, 1, 0), half_width=2e-4),
    }
    img, bands = render(mi, scene)
    exact = float(bands["NIR"].band_radiance(1500.0)) * -np.expm1(-tau)
    # 0.5 % is the issue's bound; observed ~1e-5 (float32, chord within 1e-8 of 2r for this narrow view)
    np.testing.assert_allclose(img, exact, rtol=5e-3)


@pytest.mark.parametrize("model, alpha", [("grey", 1.0), ("soot", 1.0), ("soot", 1.39)])
def test_hot_gas_in_front_of_colder_plate(mi, model, alpha):
    """L = ∫ S [B(T_g)(1 − e^(−κ_λ ℓ)) + e^(−κ_λ ℓ) ε B(T_p)] dλ, by scipy quadrature."""
    Tg, Tp, eps, ell = 1600.0, 900.0, 0.7, 0.02
    if model == "grey":
        g, kappa = 40.0, lambda lam: 40.0
    else:
        from pyrosynth.scenes.fields import SootOptics

        g = 3e-6
        kappa = lambda lam: SootOptics(alpha=alpha).absorption_coefficient(lam, g)
    grid = {
        "type": "emissive_grid",
        "temperature": Tg,
        "absorption": g,
        "absorption_model": model,
        "soot_alpha": alpha,
        "to_world": mi.ScalarTransform4f().translate([-0.05, -0.05, 0.01]).scale([0.1, 0.1, ell]),
    }
    scene = {
        "type": "scene",
        "integrator": {"type": "thermal_transfer", "max_depth": 1, "gas": grid},
        "sensor": ortho(mi, (0, 0, 1), (0, 0, 0), up=(0, 1, 0)),
        "plate": thermal_shape("rectangle", {"type": "grey", "emissivity": eps}, Tp),
    }
    for band_set in ("rgb_raytrix", "ingaas"):
        img, bands = render(mi, scene, band_set=band_set, nodes=12)
        for k, ch in enumerate(bands.channels):
            f = lambda lam: (
                rad.planck_radiance(lam, Tg) * -np.expm1(-kappa(lam) * ell)
                + np.exp(-kappa(lam) * ell) * eps * rad.planck_radiance(lam, Tp)
            )
            # 1e-4: float32 kernels and 12 Gauss nodes per band on a smooth integrand
            np.testing.assert_allclose(img[..., k], quad_band(f, ch), rtol=1e-4)


@pytest.mark.parametrize(
    "spec",
    [{"type": "conductor", "nk": "Cu"}, {"type": "conductor", "n": 0.5, "k": 6.0}, {"type": "dielectric", "n": 1.8}],
    ids=["Cu", "const", "dielectric"],
)
def test_fresnel_plate_radiance_follows_emissivity_vs_angle(mi, spec):
    """A smooth plate seen at θ shows ∫ S ε(λ, θ) B dλ (Fresnel closed form), θ from 0 to 80°."""
    m = material_from_dict(spec)
    T = 1100.0
    ch = load_band_set("ingaas")["NIR"]
    for theta_deg in (0, 20, 40, 60, 70, 80):
        th = np.radians(theta_deg)
        view = (0.0, -np.sin(th), np.cos(th))
        scene = {
            "type": "scene",
            "integrator": {"type": "thermal_transfer", "max_depth": 1},
            "sensor": ortho(mi, view, (0, 0, 0), up=(1, 0, 0)),
            "plate": thermal_shape("rectangle", spec, T),
        }
        img, _ = render(mi, scene)
        exact = quad_band(lambda lam: directional_emissivity(m, lam, np.cos(th)) * rad.planck_radiance(lam, T), ch)
        np.testing.assert_allclose(img, exact, rtol=2e-4)  # float32 Fresnel; n, k tables piecewise linear


def test_grey_plate_radiance_scales_with_emissivity(mi):
    values = []
    for eps in (0.1, 0.5, 0.9):
        scene = {
            "type": "scene",
            "integrator": {"type": "thermal_transfer", "max_depth": 1},
            "sensor": ortho(mi, (0, 0, 1), (0, 0, 0), up=(0, 1, 0)),
            "plate": thermal_shape("rectangle", {"type": "grey", "emissivity": eps}, 1000.0),
        }
        values.append(render(mi, scene)[0].mean())
    np.testing.assert_allclose(np.array(values) / values[-1], np.array([0.1, 0.5, 0.9]) / 0.9, rtol=1e-6)


def test_mitsuba_path_integrator_agrees(mi):
    """Independent transport: Mitsuba's ``path`` integrator and ``specfilm`` with our emitter and BSDF."""
    material = {"type": "grey", "emissivity": 0.6}
    T = 1100.0
    bands = load_band_set("ingaas")
    film = {"type": "specfilm", "width": 24, "height": 24}
    ch = bands["NIR"]
    film["NIR"] = {
        "type": "irregular",
        "wavelengths": ", ".join(f"{x * 1e9:.4f}" for x in ch.wavelength),
        "values": ", ".join(f"{v:.8f}" for v in ch.response),
    }
    sensor = {
        "type": "perspective",
        "fov": 70,
        "film": film,
        "to_world": mi.ScalarTransform4f().look_at(origin=[0.1, 0.2, 0.3], target=[1, 0.5, 0], up=[0, 0, 1]),
    }
    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "path", "max_depth": 3},
            "sensor": sensor,
            "box": thermal_shape("cube", material, T),
        }
    )
    img = np.array(mi.render(scene, spp=64, seed=5))[..., 0]
    # path with max_depth 3 gathers emission from up to 3 surface interactions: B (1 − ρ³), ρ = 0.4
    expected = float(ch.band_radiance(T)) * (1 - 0.4**3)
    sigma = img.std() / np.sqrt(img.size)
    assert abs(img.mean() - expected) < 5 * sigma + 2e-3 * expected  # 5σ + specfilm λ-sampling noise floor


def test_same_seed_same_image_different_seed_different(mi):
    scene = {
        "type": "scene",
        "integrator": {"type": "thermal_transfer"},
        "sensor": {
            "type": "perspective",
            "fov": 70,
            "to_world": mi.ScalarTransform4f().look_at(origin=[0.1, 0.2, 0.3], target=[1, 0.5, 0], up=[0, 0, 1]),
            "film": {"type": "hdrfilm", "width": 16, "height": 16},
        },
        "box": thermal_shape("cube", {"type": "grey", "emissivity": 0.5}, 700.0),
    }
    a, _ = render(mi, scene, spp=4, seed=11)
    b, _ = render(mi, scene, spp=4, seed=11)
    c, _ = render(mi, scene, spp=4, seed=12)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_block_sampler_gives_the_independent_samplers_numbers_block_by_block(mi):
    """Several sampling blocks in one launch (the last shorter) draw, lane by lane, what Mitsuba's ``independent``
    sampler seeded per block draws, masked draws included (a masked lane keeps its state)."""
    import drjit as dr

    from pyrosynth.sim.mitsuba.sampling import BlockSampler

    seeds, size, total = [11, 2**31 + 5, 7], 1000, 2500
    ours = BlockSampler.for_blocks(seeds, size, total)
    mask = mi.Bool(np.arange(total) % 3 != 0)
    got = [np.array(ours.next_1d()), np.array(ours.next_1d(mask)), np.array(ours.next_2d().y)]
    for b, seed in enumerate(seeds):
        n = min(size, total - b * size)
        ref = mi.load_dict({"type": "independent"})
        ref.seed(dr.opaque(mi.UInt32, seed), n)
        sl = slice(b * size, b * size + n)
        want = [np.array(ref.next_1d()), np.array(ref.next_1d(mi.Bool(np.asarray(mask)[sl]))), None]
        want[2] = np.array(ref.next_2d().y)
        for g, w in zip(got, want):
            np.testing.assert_array_equal(g[sl], w)


@pytest.mark.parametrize("estimator", ["quadrature", "tracking"])
def test_launching_blocks_together_changes_no_pixel(mi, monkeypatch, estimator):
    """The same image, bit for bit, with one sampling block per launch and with eight (the flame's volume loop
    draws from the sampler with the tracking estimator; 14 blocks of 3 rows, the last of 1: two launches)."""
    from pyrosynth.sim.mitsuba import render as render_module
    from pyrosynth.sim.mitsuba import sampling

    scene = mi.load_dict(small_flame_scene(mi, estimator=estimator))
    quad = SpectralQuadrature(bands=load_band_set("rgb_raytrix"), nodes_per_band=2)
    images = []
    for k in (1, 8):
        monkeypatch.setattr(sampling, "LAUNCH_BLOCKS", k)
        images.append(render_module.render_bands(scene, quad, spp=4, seed=3, block_lanes=288))
    assert images[0].max() > 0
    np.testing.assert_array_equal(images[0], images[1])


def small_flame_scene(mi, **grid_props):
    """A 40×20×20 Gaussian soot flame seen by a 24×40 perspective camera, 0.3 m away."""
    from pyrosynth.scenes.fields import gaussian_flame

    f = gaussian_flame(shape=(40, 20, 20), peak_soot_volume_fraction=4e-6)
    lo, hi = np.array(f.bounds_min), np.array(f.bounds_max)
    M = np.eye(4)
    M[:3, :3] = np.diag(hi - lo)
    M[:3, 3] = lo
    grid = {
        "type": "emissive_grid",
        "temperature": mi.TensorXf(f.temperature.astype(np.float32)[..., None]),
        "absorption": mi.TensorXf(f.absorption.astype(np.float32)[..., None]),
        "absorption_model": "soot",
        "to_world": mi.ScalarTransform4f(M.tolist()),
        **grid_props,
    }
    return {
        "type": "scene",
        "integrator": {"type": "thermal_transfer", "max_depth": 1, "flame": grid},
        "sensor": {
            "type": "perspective",
            "fov": 12,
            "film": {"type": "hdrfilm", "width": 24, "height": 40},
            "to_world": mi.ScalarTransform4f().look_at(origin=[0, -0.3, 0.02], target=[0, 0, 0.02], up=[0, 0, 1]),
        },
    }


def test_volume_step_error_falls_as_h_squared(mi):
    """The midpoint quadrature's error shrinks ~4× per halving of the step (controllable error)."""

    def img(step):
        return render(mi, small_flame_scene(mi, step_voxels=step), band_set="rgb_raytrix")[0]

    ref = img(1 / 32)
    errs = [np.abs(img(s) - ref).sum() / ref.sum() for s in (1.0, 0.5, 0.25)]
    assert errs[0] < 2e-2
    assert errs[1] < errs[0] / 2.5 and errs[2] < errs[1] / 2.5  # O(h²): ideal ratio 4


def test_thermal_integrator_rejects_foreign_shapes(mi):
    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "thermal_transfer"},
            "sensor": ortho(mi, (0, 0, 1), (0, 0, 0), up=(0, 1, 0)),
            "plate": {"type": "rectangle", "id": "stock", "bsdf": {"type": "diffuse"}},
        }
    )
    from pyrosynth.sim.mitsuba.render import render_bands

    with pytest.raises(ValueError, match="shape 'stock'"):
        render_bands(scene, SpectralQuadrature(bands=load_band_set("ingaas")), spp=1)


def test_temperature_map_drives_emission(mi):
    """A plate with a temperature map shows, at each pixel, the band radiance of T(u, v) there."""
    rows, cols = 4, 8
    tmap = np.linspace(700.0, 1400.0, cols)[None, :].repeat(rows, 0)
    m = json.dumps({"type": "grey", "emissivity": 1.0})
    scene = {
        "type": "scene",
        "integrator": {"type": "thermal_transfer", "max_depth": 1},
        # orthographic view of the whole rectangle [-1, 1]²: image columns sample u uniformly
        "sensor": ortho(mi, (0, 0, 1), (0, 0, 0), up=(0, 1, 0), half_width=1.0, res=(64, 4)),
        "plate": {
            "type": "rectangle",
            "emitter": {"type": "thermal", "material": m, "temperature_map": mi.TensorXf(tmap.astype(np.float32))},
            "bsdf": {"type": "kirchhoff", "material": m},
        },
    }
    img, bands = render(mi, scene, jitter=False)
    ch = bands["NIR"]
    # pixel centres sample u = (i + 0.5)/64 left to right (camera above the plate, image up = +y)
    u = (np.arange(64) + 0.5) / 64
    T_u = np.interp(u * cols - 0.5, np.arange(cols), tmap[0])  # bilinear texels at (j + 0.5)/cols, clamped
    expected = ch.band_radiance(T_u)
    np.testing.assert_allclose(img[1, :, 0], expected, rtol=1e-4)  # float32 texture look-up and Planck


def test_two_volumes_compose_in_entry_order(mi):
    """Front slab (T1, κ1) and back slab (T2, κ2): L = L1 + e^(−κ1 d) L2, whatever their order in the dict."""
    T1, k1, T2, k2, d = 1200.0, 40.0, 1900.0, 25.0, 0.01

    def slab(y0, T, k):
        return {
            "type": "emissive_grid",
            "temperature": T,
            "absorption": k,
            "to_world": mi.ScalarTransform4f().translate([-0.05, y0, -0.05]).scale([0.1, d, 0.1]),
        }

    scene = {
        "type": "scene",
        "integrator": {
            "type": "thermal_transfer",
            "max_depth": 1,
            "a_back": slab(0.0, T2, k2),
            "b_front": slab(-0.02, T1, k1),
        },
        "sensor": ortho(mi, (0, -1, 0), (0, 0, 0), up=(0, 0, 1)),
    }
    img, bands = render(mi, scene)
    ch = bands["NIR"]
    expected = float(ch.band_radiance(T1)) * -np.expm1(-k1 * d) + np.exp(-k1 * d) * float(
        ch.band_radiance(T2)
    ) * -np.expm1(-k2 * d)
    np.testing.assert_allclose(img, expected, rtol=1e-5)  # grey κ: exact per wavelength; float32


def _gridded_soot_slab(mi, estimator, Tg, g, ell, alpha, q=1.0):
    full = lambda v: mi.TensorXf(np.full((4, 4, 4, 1), v, np.float32))
    return {
        "type": "emissive_grid",
        "temperature": full(Tg),
        "absorption": full(g),
        "absorption_model": "soot",
        "soot_alpha": alpha,
        "estimator": estimator,
        "tracking_density": q,
        "to_world": mi.ScalarTransform4f().translate([-0.05, -0.05, 0.01]).scale([0.1, 0.1, ell]),
    }


def test_tracking_estimator_is_unbiased_for_emission_and_transmittance(mi):
    """Collision estimator + ratio tracking through soot (α = 1.39) in front of a grey plate: the mean over
    4096 pixels × 4 spp equals the scipy band integral of B(T_g)(1 − e^(−κ_λ ℓ)) + e^(−κ_λ ℓ) ε B(T_p)
    within 4 standard errors (estimated from the pixels, which all see the same chord)."""
    from pyrosynth.scenes.fields import SootOptics

    Tg, Tp, eps, ell, g, alpha = 1600.0, 900.0, 0.7, 0.02, 3e-6, 1.39
    kappa = lambda lam: SootOptics(alpha=alpha).absorption_coefficient(lam, g)
    for q in (1.0, 3.0):
        scene = {
            "type": "scene",
            "integrator": {
                "type": "thermal_transfer",
                "max_depth": 1,
                "gas": _gridded_soot_slab(mi, "tracking", Tg, g, ell, alpha, q),
            },
            "sensor": ortho(mi, (0, 0, 1), (0, 0, 0), up=(0, 1, 0), res=(64, 64)),
            "plate": thermal_shape("rectangle", {"type": "grey", "emissivity": eps}, Tp),
        }
        img, bands = render(mi, scene, band_set="rgb_raytrix", spp=4, nodes=12)
        for k, ch in enumerate(bands.channels):
            f = lambda lam: (
                rad.planck_radiance(lam, Tg) * -np.expm1(-kappa(lam) * ell)
                + np.exp(-kappa(lam) * ell) * eps * rad.planck_radiance(lam, Tp)
            )
            px = img[..., k].ravel()
            se = px.std(ddof=1) / np.sqrt(px.size)
            assert 0 < se < 0.02 * px.mean()  # it is a Monte Carlo estimate, and a useful one
            assert abs(px.mean() - quad_band(f, ch)) < 4 * se


def test_tracking_estimator_agrees_with_quadrature_on_a_flame(mi):
    """Heterogeneous soot flame: image totals per band from 8 independent tracking renders (q = 64) agree with the
    fine-step quadrature (step 1/8 voxel: O(h²) error ~1e-4) within 4 standard errors; same seed, same image."""

    def scene(estimator):
        return small_flame_scene(mi, step_voxels=0.125, estimator=estimator, tracking_density=64.0)

    # rays through pixel centres (jitter off): the only randomness left is the estimator's
    exact = render(mi, scene("quadrature"), band_set="rgb_raytrix", jitter=False)[0].sum(axis=(0, 1))
    totals = np.array(
        [
            render(mi, scene("tracking"), band_set="rgb_raytrix", spp=32, seed=s, jitter=False)[0].sum(axis=(0, 1))
            for s in range(8)
        ]
    )
    se = totals.std(axis=0, ddof=1) / np.sqrt(len(totals))
    assert np.all(se > 0) and np.all(se < 0.015 * exact)
    assert np.all(np.abs(totals.mean(axis=0) - exact) < 4 * se), (totals.mean(axis=0) / exact - 1, se / exact)
    again = render(mi, scene("tracking"), band_set="rgb_raytrix", spp=32, seed=0, jitter=False)[0].sum(axis=(0, 1))
    np.testing.assert_array_equal(again, totals[0])


@pytest.mark.parametrize(
    "props, message",
    [({"estimator": "delta"}, "estimator"), ({"estimator": "tracking", "tracking_density": 0.5}, "tracking_density")],
)
def test_emissive_grid_rejects_bad_estimator_settings(mi, props, message):
    grid = {"type": "emissive_grid", "temperature": 1500.0, "absorption": 10.0, **props}
    with pytest.raises(RuntimeError, match=message):
        mi.load_dict(
            {
                "type": "scene",
                "integrator": {"type": "thermal_transfer", "gas": grid},
                "sensor": ortho(mi, (0, 0, 1), (0, 0, 0), up=(0, 1, 0)),
            }
        )


def test_render_settings_choose_the_volume_estimator(mi):
    """``[render] volume_estimator / tracking_density / volume_quadrature`` reach every volume of the Mitsuba
    scene (the default rule is ``cells``)."""
    from pyrosynth.sim.mitsuba.scene import mitsuba_scene_dict, parse_scene

    doc = {
        "name": "t",
        "render": {"volume_estimator": "tracking", "tracking_density": 4.0, "volume_quadrature": "midpoint"},
        "camera": [
            {
                "name": "c",
                "bands": "rgb_raytrix",
                "resolution": [8, 6],
                "fov_deg": 20.0,
                "position": [0.0, -0.5, 0.02],
                "look_at": [0.0, 0.0, 0.02],
            }
        ],
        "flame": [{"name": "f", "type": "candle"}],
    }
    d = mitsuba_scene_dict(parse_scene(doc))
    vols = [v for v in d["integrator"].values() if isinstance(v, dict) and v.get("type") == "emissive_grid"]
    assert vols and all(v["estimator"] == "tracking" and v["tracking_density"] == 4.0 for v in vols)
    assert all(v["quadrature"] == "midpoint" for v in vols)
    assert mi.load_dict(d) is not None
    doc["render"] = {}
    vols = [v for v in mitsuba_scene_dict(parse_scene(doc))["integrator"].values() if isinstance(v, dict)]
    assert all(v["quadrature"] == "cells" for v in vols if v.get("type") == "emissive_grid")
