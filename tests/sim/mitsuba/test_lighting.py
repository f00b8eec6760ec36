"""Lamps and the projector in the thermal_transfer integrator, against closed forms and scipy.

Oracles: a Lambertian plate under a point lamp shows L = ρ/π · Φ/(4π d²) cos θ · ∫ S s dλ;
the inverse-square law; a directional source L = ρ/π E cos θ; an occluder's shadow; the
projector's pattern reappearing in a co-located camera; the LED's narrow line integrated
with its own quadrature against scipy; Mitsuba's own ``path`` integrator as an independent
transport implementation for two-bounce lamp light.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import integrate

from pyrosynth.scenes.lights import BlackbodySpectrum, GaussianLineSpectrum
from pyrosynth.sim.physics import radiometry as rad
from pyrosynth.sim.physics.light_spectra import line_quadrature, spectral_density
from pyrosynth.sim.physics.spectral import SpectralQuadrature, load_band_set

TUNGSTEN = BlackbodySpectrum(temperature=3000.0)
LED = GaussianLineSpectrum(peak_wavelength=940e-9, fwhm=50e-9)


def quad_band(f, ch, lo=None, hi=None):
    """∫ f(λ) S(λ) dλ by adaptive quadrature on each interval of the response table (optionally clipped)."""
    g = lambda lam: f(lam) * np.interp(lam, ch.wavelength, ch.response, left=0.0, right=0.0)
    edges = ch.wavelength
    if lo is not None:
        edges = np.union1d(edges[(edges > lo) & (edges < hi)], [lo, hi])
    return sum(integrate.quad(g, a, b, epsrel=1e-12, limit=200)[0] for a, b in zip(edges[:-1], edges[1:]))


def ortho(mi, origin, target, up=(0, 0, 1), half_width=1e-6, res=(4, 4)):
    return {
        "type": "orthographic",
        "to_world": mi.ScalarTransform4f()
        .look_at(origin=list(origin), target=list(target), up=list(up))
        .scale([half_width, half_width, 1.0]),
        "film": {"type": "hdrfilm", "width": res[0], "height": res[1]},
    }


_ids = iter(range(10**9))  # unique emitter names


def plate(material, T=1.0, **extra):
    m = json.dumps(material)  # mi.load_dict merges equal dictionaries (ignoring 'id'): name each emitter
    return {
        "type": "rectangle",
        "emitter": {"type": "thermal", "material": m, "temperature": T, "object_name": f"e{next(_ids)}"},
        "bsdf": {"type": "kirchhoff", "material": m},
        **extra,
    }


def lamp(mi, position, flux=50.0, spectrum=TUNGSTEN):
    return {
        "type": "lamp",
        "kind": "point",
        "position": mi.ScalarPoint3f(position),
        "power": flux,
        "spectrum": json.dumps(spectrum.to_dict()),
    }


def render(mi, scene, band_set="ingaas", spp=1, nodes=8):
    from pyrosynth.sim.mitsuba.render import render_bands

    bands = load_band_set(band_set)
    return render_bands(mi.load_dict(scene), SpectralQuadrature(bands=bands, nodes_per_band=nodes), spp=spp), bands


def test_spectral_shapes_are_normalised_and_drjit_matches_numpy(mi):
    lam = np.geomspace(1e-8, 1e-3, 400_001)
    for spec in (
        TUNGSTEN,
        LED,
        BlackbodySpectrum(temperature=2800.0, wavelength=np.array([400e-9, 2e-6]), emissivity=np.array([0.45, 0.3])),
    ):
        s = spectral_density(spec, lam)
        assert np.sum(0.5 * (s[1:] + s[:-1]) * np.diff(lam)) == pytest.approx(1.0, rel=1e-6)  # trapezoid on 4e5 nodes
        from pyrosynth.sim.mitsuba import drjit_physics as drp

        x = np.linspace(400e-9, 1800e-9, 301)
        got = np.array(drp.spectral_density(spec, mi.Float(x)))
        np.testing.assert_allclose(
            got, spectral_density(spec, x), rtol=3e-5, atol=1e-6 * spectral_density(spec, x).max()
        )


@pytest.mark.parametrize("theta_deg", [0.0, 60.0])
def test_lambertian_plate_under_a_point_lamp(mi, theta_deg):
    """L = ρ/π · Φ/(4π d²) · cos θ · ∫ S s dλ  (+ the plate's own negligible 1 K emission)."""
    d, rho, flux = 0.4, 0.7, 50.0
    th = math.radians(theta_deg)
    pos = (d * math.sin(th), 0.0, d * math.cos(th))
    scene = {
        "type": "scene",
        "integrator": {"type": "thermal_transfer", "max_depth": 1, "lamp": lamp(mi, pos, flux)},
        "sensor": ortho(mi, (0, 0, 1), (0, 0, 0), up=(0, 1, 0)),
        "plate": plate({"type": "grey", "emissivity": 1 - rho}),
    }
    for band_set in ("ingaas", "rgb_raytrix"):
        img, bands = render(mi, scene, band_set)
        for k, ch in enumerate(bands.channels):
            exact = (
                rho
                / math.pi
                * flux
                / (4 * math.pi * d * d)
                * math.cos(th)
                * quad_band(lambda lam: spectral_density(TUNGSTEN, lam), ch)
            )
            # float32 kernels (~1e-6) and 8 Gauss nodes on a smooth Planck shape (< 1e-6)
            np.testing.assert_allclose(img[..., k], exact, rtol=2e-5)


def test_inverse_square_law_and_shadow(mi):
    base = {
        "type": "scene",
        "sensor": ortho(mi, (0, 0, 1), (0, 0, 0), up=(0, 1, 0)),
        "plate": plate({"type": "grey", "emissivity": 0.5}),
    }
    vals = []
    for d in (0.3, 0.6, 1.2):
        scene = dict(base, integrator={"type": "thermal_transfer", "max_depth": 1, "lamp": lamp(mi, (0, 0, d))})
        vals.append(render(mi, scene)[0].mean())
    np.testing.assert_allclose(np.array(vals) / vals[0], [1, 1 / 4, 1 / 16], rtol=1e-5)  # float32
    # a small occluder halfway blocks the lamp: only the plate's own (1 K: zero in band) emission remains
    occluder = plate(
        {"type": "grey", "emissivity": 1.0}, T=1.0, to_world=mi.ScalarTransform4f().translate([0, 0, 0.3]).scale(0.01)
    )
    scene = dict(
        base, integrator={"type": "thermal_transfer", "max_depth": 1, "lamp": lamp(mi, (0, 0, 0.6))}, occluder=occluder
    )
    assert np.all(render(mi, scene)[0] == 0.0)
    # the camera sees the plate past the occluder's edge from the side: lit again outside the shadow
    scene["sensor"] = ortho(mi, (0.5, 0, 1), (0.5, 0, 0), up=(0, 1, 0))
    scene["plate"] = plate({"type": "grey", "emissivity": 0.5}, to_world=mi.ScalarTransform4f().scale(2.0))
    assert np.all(render(mi, scene)[0] > 0)


def test_directional_light_is_uniform(mi):
    E, rho = 20.0, 0.99
    th = math.radians(30)
    direction = [-math.sin(th), 0.0, -math.cos(th)]  # travelling down onto the z = 0 plate
    scene = {
        "type": "scene",
        "integrator": {
            "type": "thermal_transfer",
            "max_depth": 1,
            "sun": {
                "type": "lamp",
                "kind": "directional",
                "direction": mi.ScalarVector3f(direction),
                "power": E,
                "spectrum": json.dumps(TUNGSTEN.to_dict()),
            },
        },
        "sensor": ortho(mi, (0, 0, 1), (0, 0, 0), up=(0, 1, 0), half_width=0.9, res=(9, 9)),
        "plate": plate({"type": "grey", "emissivity": 1 - rho}),
    }
    img, bands = render(mi, scene)
    exact = rho / math.pi * E * math.cos(th) * quad_band(lambda lam: spectral_density(TUNGSTEN, lam), bands["NIR"])
    np.testing.assert_allclose(img, exact, rtol=2e-5)  # uniform over the whole plate, float32


def test_line_quadrature_matches_scipy_and_naive_nodes_do_not():
    bands = load_band_set("ingaas")
    ch = bands["NIR"]
    x, W = line_quadrature(bands, LED, 8)
    assert x.size == 8 and np.all(np.abs(x - 940e-9) < 8 * LED.sigma)
    lo, hi = 940e-9 - 8 * LED.sigma, 940e-9 + 8 * LED.sigma
    for f in (
        lambda lam: np.ones_like(lam),
        lambda lam: rad.planck_radiance(lam, 1200.0),
        lambda lam: np.exp(-6 * np.pi * 0.26 * 2e-6 / lam * 0.01),
    ):  # soot transmittance, 2 ppm over 1 cm
        exact = quad_band(lambda lam: spectral_density(LED, lam) * f(lam), ch, lo, hi)
        assert W[0] @ f(x) == pytest.approx(exact, rel=1e-8)  # Gauss rule of S·s dλ: exact for smooth f
    q = SpectralQuadrature(bands=bands, nodes_per_band=8)
    naive = q.integrate(spectral_density(LED, q.wavelengths))[0]
    assert abs(naive / (W[0].sum()) - 1) > 0.05  # the band's own nodes miss a 50 nm line badly
    assert line_quadrature(load_band_set("rgb_raytrix"), LED, 8)[0].size <= 8  # at most the R tail


def test_projector_led_on_a_spectral_plate(mi):
    """L = I₀ cos θ/(π d²) ∫ S s_LED (1 − ε(λ)) dλ for a plate whose ε varies across the line."""
    I0, d = 0.2, 0.5
    material = {"type": "diffuse", "wavelength_nm": [800.0, 1100.0], "emissivity": [0.1, 0.6]}
    eps = lambda lam: np.interp(lam, [800e-9, 1100e-9], [0.1, 0.6])
    to_world = mi.ScalarTransform4f().look_at(origin=[0, 0, d], target=[0, 0, 0], up=[0, 1, 0])
    scene = {
        "type": "scene",
        "integrator": {
            "type": "thermal_transfer",
            "max_depth": 1,
            "proj": {
                "type": "pattern_projector",
                "to_world": to_world,
                "fov": 20.0,
                "intensity": I0,
                "pattern": mi.TensorXf(np.ones((8, 8, 1), np.float32)),
                "spectrum": json.dumps(LED.to_dict()),
            },
        },
        "sensor": ortho(mi, (0, 0, 1), (0, 0, 0), up=(0, 1, 0)),
        "plate": plate(material),
    }
    img, bands = render(mi, scene)
    lo, hi = 940e-9 - 8 * LED.sigma, 940e-9 + 8 * LED.sigma
    exact = (
        I0
        / (math.pi * d * d)
        * quad_band(lambda lam: spectral_density(LED, lam) * (1 - eps(lam)), bands["NIR"], lo, hi)
    )
    np.testing.assert_allclose(img, exact, rtol=2e-5)  # float32; line quadrature ~1e-9


def test_projector_pattern_reappears_in_a_colocated_camera(mi):
    """Projector and camera share centre, axis and field of view, so film position = pattern (u, v):
    pixel = mean over the pixel of P_bilinear(u, v) · ρ/π · I₀ cos θ/d² · ∫ S s dλ, with
    cos θ/d² = (1 + a² + b²)^(-3/2) / D² for a wall at distance D squarely in front."""
    from pyrosynth.scenes.temperature_maps import map_temperature_at  # the renderer's texel-centre bilinear convention
    from pyrosynth.sim.mitsuba.render import render_bands

    rng = np.random.default_rng(4)
    rows, cols = 6, 8
    pattern = (rng.uniform(size=(rows, cols)) > 0.5).astype(np.float32)
    D, fov, I0, rho = 0.5, 30.0, 1.0, 0.8
    to_world = mi.ScalarTransform4f().look_at(origin=[0, -D, 0], target=[0, 0, 0], up=[0, 0, 1])
    res = (32, 24)
    sensor = {
        "type": "perspective",
        "fov": fov,
        "fov_axis": "x",
        "to_world": to_world,
        "film": {"type": "hdrfilm", "width": res[0], "height": res[1], "rfilter": {"type": "box"}},
    }
    scene = mi.load_dict(
        {
            "type": "scene",
            "sensor": sensor,
            "integrator": {
                "type": "thermal_transfer",
                "max_depth": 1,
                "proj": {
                    "type": "pattern_projector",
                    "to_world": to_world,
                    "fov": fov,
                    "intensity": I0,
                    "pattern": mi.TensorXf(pattern[..., None]),
                    "spectrum": json.dumps(LED.to_dict()),
                },
            },
            "wall": plate(
                {"type": "grey", "emissivity": 1 - rho},
                to_world=mi.ScalarTransform4f().rotate([1, 0, 0], 90).scale(0.5),
            ),
        }
    )
    bands = load_band_set("ingaas")
    img = render_bands(scene, SpectralQuadrature(bands=bands, nodes_per_band=4), spp=256, seed=1)[..., 0]
    # expected: 16 × 16 deterministic sub-samples per pixel
    sub = (np.arange(16) + 0.5) / 16
    u = ((np.arange(res[0])[:, None] + sub[None, :]) / res[0]).ravel()
    v = ((np.arange(res[1])[:, None] + sub[None, :]) / res[1]).ravel()
    U, V = np.meshgrid(u, v)
    tx = math.tan(math.radians(fov) / 2)
    a, b = (2 * U - 1) * tx, (2 * V - 1) * tx * rows / cols
    line = line_quadrature(bands, LED, 8)[1][0].sum()  # ∫ S s dλ
    f = map_temperature_at(pattern, U, V) * (1 + a * a + b * b) ** -1.5 / D**2 * rho / math.pi * I0 * line
    expected = f.reshape(res[1], 16, res[0], 16).mean(axis=(1, 3))
    # 256 jittered rays per pixel over a bilinear ramp: per-pixel MC error < 3 % of the peak; the mean to ~0.3 %
    assert img.mean() == pytest.approx(expected.mean(), rel=1e-2)
    assert np.abs(img - expected).max() < 0.06 * expected.max()
    assert np.corrcoef(img.ravel(), expected.ravel())[0, 1] > 0.995


def test_mitsuba_path_agrees_on_two_bounce_lamp_light(mi):
    """Independent transport: Mitsuba's ``path`` with the same lamp as a scene emitter, a corner of two plates."""
    material = {"type": "grey", "emissivity": 0.4}
    walls = {
        "floor": plate(material, to_world=mi.ScalarTransform4f().scale(0.5)),
        "wall": plate(
            material, to_world=mi.ScalarTransform4f().translate([0, 0.5, 0.5]).rotate([1, 0, 0], 90).scale(0.5)
        ),
    }
    cam = mi.ScalarTransform4f().look_at(origin=[0.3, -0.8, 0.6], target=[0, 0.2, 0.1], up=[0, 0, 1])
    bands = load_band_set("ingaas")
    ch = bands["NIR"]
    lamp_dict = lamp(mi, (0.1, -0.2, 0.5))
    ours = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "thermal_transfer", "max_depth": 2, "l": lamp_dict},
            "sensor": {
                "type": "perspective",
                "fov": 40,
                "to_world": cam,
                "film": {"type": "hdrfilm", "width": 24, "height": 24},
            },
            **walls,
        }
    )
    from pyrosynth.sim.mitsuba.render import render_bands

    a = render_bands(ours, SpectralQuadrature(bands=bands, nodes_per_band=8), spp=64, seed=2)[..., 0]
    film = {
        "type": "specfilm",
        "width": 24,
        "height": 24,
        "NIR": {
            "type": "irregular",
            "wavelengths": ", ".join(f"{x * 1e9:.4f}" for x in ch.wavelength),
            "values": ", ".join(f"{v:.8f}" for v in ch.response),
        },
    }
    theirs = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "path", "max_depth": 3},
            "l": lamp_dict,
            "sensor": {"type": "perspective", "fov": 40, "to_world": cam, "film": film},
            **walls,
        }
    )
    b = np.array(mi.render(theirs, spp=256, seed=3))[..., 0]
    # totals over the image: path's λ sampling and the indirect bounce are Monte Carlo (5σ from the pixel spread)
    sa, sb = a.mean(), b.mean()
    sigma = math.hypot(a.std() / math.sqrt(a.size * 64), b.std() / math.sqrt(b.size * 256))
    assert sb > 0 and abs(sa - sb) < 5 * sigma + 5e-3 * sb


def test_shadow_rays_are_attenuated_by_volumes(mi):
    """Lamp straight above, camera straight above, a grey slab between: L = ρ/π E e^(−2κℓ) (Beer–Lambert twice)."""
    kappa, ell, rho, d, flux = 30.0, 0.01, 0.6, 0.5, 40.0
    slab = {
        "type": "emissive_grid",
        "temperature": 1.0,
        "absorption": kappa,  # 1 K: no emission in band
        "to_world": mi.ScalarTransform4f().translate([-0.2, -0.2, 0.1]).scale([0.4, 0.4, ell]),
    }
    scene = {
        "type": "scene",
        "integrator": {"type": "thermal_transfer", "max_depth": 1, "gas": slab, "lamp": lamp(mi, (0, 0, d), flux)},
        "sensor": ortho(mi, (0, 0, 1), (0, 0, 0), up=(0, 1, 0)),
        "plate": plate({"type": "grey", "emissivity": 1 - rho}),
    }
    img, bands = render(mi, scene)
    exact = (
        rho
        / math.pi
        * flux
        / (4 * math.pi * d * d)
        * math.exp(-2 * kappa * ell)
        * quad_band(lambda lam: spectral_density(TUNGSTEN, lam), bands["NIR"])
    )
    np.testing.assert_allclose(img, exact, rtol=2e-5)  # uniform volumes are integrated in closed form; float32


def test_mitsuba_render_with_sampled_wavelengths_agrees_with_band_quadrature(mi):
    """The integrator's ``sample`` path (Mitsuba's sampled λ, Dr.Jit spectral shapes) against band mode."""
    from pyrosynth.sim.mitsuba.render import render_bands

    bands = load_band_set("ingaas")
    ch = bands["NIR"]
    film = {
        "type": "specfilm",
        "width": 8,
        "height": 8,
        "NIR": {
            "type": "irregular",
            "wavelengths": ", ".join(f"{x * 1e9:.4f}" for x in ch.wavelength),
            "values": ", ".join(f"{v:.8f}" for v in ch.response),
        },
    }
    to_world = mi.ScalarTransform4f().look_at(origin=[0, 0, 0.5], target=[0, 0, 0], up=[0, 1, 0])
    proj = {
        "type": "pattern_projector",
        "to_world": to_world,
        "fov": 20.0,
        "intensity": 0.2,
        "pattern": mi.TensorXf(np.ones((4, 4, 1), np.float32)),
        "spectrum": json.dumps(LED.to_dict()),
    }
    common = {"plate": plate({"type": "grey", "emissivity": 0.3})}
    integ = {"type": "thermal_transfer", "max_depth": 1, "proj": proj, "lamp": lamp(mi, (0.1, 0, 0.4))}
    a = render_bands(
        mi.load_dict(
            {"type": "scene", "integrator": integ, "sensor": ortho(mi, (0, 0, 1), (0, 0, 0), up=(0, 1, 0)), **common}
        ),
        SpectralQuadrature(bands=bands, nodes_per_band=8),
        spp=1,
    )[..., 0]
    sensor = ortho(mi, (0, 0, 1), (0, 0, 0), up=(0, 1, 0))
    sensor["film"] = film
    b = np.array(
        mi.render(mi.load_dict({"type": "scene", "integrator": integ, "sensor": sensor, **common}), spp=512, seed=4)
    )[..., 0]
    # specfilm's wavelength sampling is Monte Carlo: 64 pixels x 512 samples, 5σ of the pixel spread
    sigma = b.std() / math.sqrt(b.size) + 1e-12
    assert abs(b.mean() - a.mean()) < 5 * sigma + 2e-3 * a.mean()
