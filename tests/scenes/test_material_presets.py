"""Material presets: every preset builds, is physical, and the paper's plates behave as the paper says."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.scenes.material_presets import MATERIAL_PRESETS, material_preset, preset_names
from pyrosynth.scenes.material_tables import material_from_dict
from pyrosynth.sim.physics.emissivity import directional_emissivity
from pyrosynth.sim.physics.fresnel import fresnel_emissivity


@pytest.mark.parametrize("name", sorted(MATERIAL_PRESETS))
def test_every_preset_is_physical_and_described(name):
    p = MATERIAL_PRESETS[name]
    assert p.kind in ("data", "model") and len(p.description) > 20
    m = material_preset(name)
    lam = np.array([450e-9, 650e-9, 1000e-9, 1550e-9])[:, None]
    eps = directional_emissivity(m, lam, np.cos(np.radians(np.arange(0, 90, 5.0)))[None, :])
    assert np.all((eps >= 0) & (eps <= 1))
    # scene files may name it bare or as { preset = ... }
    assert material_from_dict(name).to_dict() == m.to_dict() == material_from_dict({"preset": name}).to_dict()


def test_silver_painted_copper_emissivity_rises_with_angle_to_80_degrees():
    m = material_preset("silver_painted_copper")
    theta = np.radians(np.arange(0, 81, 1.0))
    eps = directional_emissivity(m, 1.3e-6, np.cos(theta))
    np.testing.assert_allclose(eps, fresnel_emissivity(np.cos(theta), 4.0, 6.0), rtol=1e-14)  # Fresnel, N = 4 + 6i
    assert np.all(np.diff(eps) > 0)  # ε(θ) rises monotonically over the paper's 0-80° series
    assert 0.2 < eps[0] < 0.35 and eps[-1] > 1.3 * eps[0]


def test_flat_blackbody_is_isotropic_and_high():
    m = material_preset("flat_blackbody")
    eps = directional_emissivity(m, 1.3e-6, np.cos(np.radians(np.arange(0, 90, 10.0))))
    assert np.all(eps == eps[0]) and 0.95 <= eps[0] <= 1.0


def test_oxidised_steel_falls_towards_grazing_like_a_dielectric():
    m = material_preset("oxidised_steel")
    th = np.radians([0, 30, 60, 80])
    eps = directional_emissivity(m, 1e-6, np.cos(th))
    np.testing.assert_allclose(eps, fresnel_emissivity(np.cos(th), 2.2), atol=2e-3)  # 2.5° table, linear in θ
    assert np.all(np.diff(eps) < 0)


def test_unknown_preset_names_the_choices():
    with pytest.raises(ValueError, match="unknown material preset 'unobtainium'; presets are"):
        material_from_dict("unobtainium", "plate 'p'.material")
    with pytest.raises(ValueError, match="only the key 'preset'"):
        material_from_dict({"preset": "black_coating", "emissivity": 0.3})
    assert "silver_painted_copper" in preset_names()


def test_silver_paint_diffuse_has_the_silver_plates_emissivity_and_scatters():
    """The plate the stereo case projects speckle on: silver_painted_copper's ε(θ) (Fresnel, N = 4 + 6i) on its
    1° table — exact at the nodes, within the linear interpolation error between them — but diffuse."""
    from pyrosynth.sim.physics.emissivity import is_specular

    diffuse, smooth = material_preset("silver_paint_diffuse"), material_preset("silver_painted_copper")
    nodes = np.radians(np.arange(0.0, 89.0, 1.0))
    np.testing.assert_allclose(
        directional_emissivity(diffuse, 1.3e-6, np.cos(nodes)), fresnel_emissivity(np.cos(nodes), 4.0, 6.0), rtol=1e-12
    )
    mid = np.radians(np.arange(0.5, 80.0, 1.0))
    # linear interpolation over h = 1°: error h² |ε''| / 8, |ε''| growing toward the peak near 82° to ~8e-4 per
    # deg² at 80° (measured 1.6e-4 at 79.5°, < 1e-5 below 60°)
    np.testing.assert_allclose(
        directional_emissivity(diffuse, 1.3e-6, np.cos(mid)),
        directional_emissivity(smooth, 1.3e-6, np.cos(mid)),
        atol=2.5e-4,
    )
    assert is_specular(smooth) and not is_specular(diffuse)
