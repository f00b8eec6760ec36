"""Materials: shipped optical constants, dictionary forms, validation."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.scenes.material_tables import material_from_dict
from pyrosynth.scenes.materials import (
    ConductorMaterial,
    DiffuseMaterial,
    load_optical_constants,
    optical_constant_names,
)
from pyrosynth.sim.physics.emissivity import directional_emissivity
from pyrosynth.sim.physics.fresnel import fresnel_reflectance


def test_shipped_tables_cover_400_to_1800_nm_with_sources():
    assert {"Ag", "Al", "Cu", "Fe"} <= set(optical_constant_names())
    for name in ("Ag", "Al", "Cu", "Fe"):
        m = load_optical_constants(name)
        assert m.wavelength[0] <= 400e-9 and m.wavelength[-1] >= 1800e-9
        assert np.all(m.n > 0) and np.all(m.k >= 0)
        assert "Phys. Rev. B" in m.source or "Appl. Opt." in m.source


# Normal-incidence reflectance bands from handbook values (Palik; Bass, Handbook of Optics Vol. IV):
# the shipped tables must fall inside them.
EXPECTED_R = {
    ("Ag", 650e-9): (0.97, 0.995),
    ("Ag", 1550e-9): (0.98, 0.999),
    ("Al", 650e-9): (0.88, 0.93),
    ("Al", 815e-9): (0.85, 0.89),
    ("Al", 1550e-9): (0.95, 0.985),
    ("Cu", 450e-9): (0.45, 0.65),
    ("Cu", 1000e-9): (0.95, 0.99),
    ("Fe", 650e-9): (0.50, 0.62),
    ("Fe", 1550e-9): (0.62, 0.78),
}


@pytest.mark.parametrize("key", sorted(EXPECTED_R), ids=lambda k: f"{k[0]}@{k[1] * 1e9:.0f}nm")
def test_normal_reflectance_is_plausible(key):
    name, lam = key
    m = load_optical_constants(name)
    n, k = np.interp(lam, m.wavelength, m.n), np.interp(lam, m.wavelength, m.k)
    lo, hi = EXPECTED_R[key]
    assert lo <= float(fresnel_reflectance(1.0, n, k)) <= hi


@pytest.mark.parametrize("name", ["Ag", "Al", "Cu", "Fe"])
def test_metal_emissivity_rises_with_angle(name):
    m = load_optical_constants(name)
    theta = np.radians(np.arange(0, 61, 5.0))
    for lam in (650e-9, 1000e-9, 1550e-9):
        eps = directional_emissivity(m, lam, np.cos(theta))
        assert np.all(np.diff(eps) > 0), (name, lam)  # Fresnel: a metal's ε(θ) grows from 0° to its peak (> 60°)


def test_dictionary_round_trip():
    for spec in (
        {"type": "grey", "emissivity": 0.3},
        {"type": "conductor", "n": 0.2, "k": 3.0},
        {"type": "dielectric", "n": 1.5},
        {
            "type": "tabulated",
            "wavelength_nm": [900.0, 1700.0],
            "angle_deg": [0.0, 80.0],
            "emissivity": [[0.2, 0.4], [0.3, 0.5]],
        },
    ):
        m = material_from_dict(spec)
        again = material_from_dict(m.to_dict())
        assert again.to_dict() == m.to_dict()
    m = material_from_dict({"type": "conductor", "nk": "Cu"})
    assert isinstance(m, ConductorMaterial) and m.name == "Cu"
    assert isinstance(material_from_dict({"type": "grey", "emissivity": 1}), DiffuseMaterial)


@pytest.mark.parametrize(
    "spec, match",
    [
        ({"type": "grey", "emissivity": 1.5}, r"emissivity must be within \[0, 1\]"),
        ({"type": "grey", "emissivity": -0.1}, r"emissivity must be within \[0, 1\]"),
        ({"type": "grey"}, "missing key 'emissivity'"),
        ({"type": "grey", "emissivity": 0.5, "colour": 1}, "unknown key"),
        ({"type": "conductor", "nk": "Unobtainium"}, "unknown optical-constant table"),
        ({"type": "conductor", "n": -1.0, "k": 2.0}, "n must be > 0"),
        ({"type": "plasma"}, "type must be one of"),
        (
            {"type": "tabulated", "wavelength_nm": [900.0], "angle_deg": [0.0, 100.0], "emissivity": [[0.2, 0.3]]},
            r"angle_deg must be within \[0, 90\] deg; got values in \[0.0, 100.0\]",
        ),
        (
            {"type": "diffuse", "wavelength_nm": [9e-7, 1.7e-6], "emissivity": [0.2, 0.3]},
            "wavelength_nm .* nm; got .* metres passed where nanometres",
        ),
    ],
)
def test_bad_materials_name_the_problem(spec, match):
    with pytest.raises(ValueError, match=match):
        material_from_dict(spec, "plate 'x'.material")
