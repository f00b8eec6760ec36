"""Lab knowledge: every input recon is given departs from the truth by a recorded, physically sized deviation.

Oracles: closed forms (a Gaussian band's centroid after a known shift, a reflectometer's ε = 1 − ρ at its
nodes, the stage's rounding), and the exact identity of the oracle run.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from pyrosynth.scenes.material_tables import material_from_dict
from pyrosynth.sim.physics.emissivity import directional_emissivity
from pyrosynth.sim.physics.spectral import SpectralResponse, load_band_set
from pyrosynth.validation.knowledge import HOTTEL_BROUGHTON_ALPHA, LabKnowledge, band_shift_limit_nm, check_band_shift


def gaussian_band(centre: float, sigma: float, name: str = "X") -> SpectralResponse:
    lam = np.arange(centre - 8 * sigma, centre + 8 * sigma, 0.5e-9)
    return SpectralResponse(name=name, wavelength=lam, response=np.exp(-0.5 * ((lam - centre) / sigma) ** 2))


def centroid(lam, S):
    return float(np.sum(lam * S) / np.sum(S))


def test_datasheet_band_moves_by_the_recorded_shift():
    """A Gaussian band's data-sheet centroid sits at the unit's centroid minus the recorded shift: the sheet is
    the typical curve, the unit deviates from it (smoothing a symmetric band keeps its centroid; 10 nm
    sampling of a 25 nm wide Gaussian moves it by < 0.05 nm)."""
    k = LabKnowledge(seed=3)
    band = gaussian_band(600e-9, 25e-9)
    sheet = k.datasheet_channel(band)
    rec = k.records["band X"]
    shift = rec["deviation"]["centre_shift_nm"] * 1e-9
    assert abs(shift) > 0.05e-9  # a draw of σ = 2 nm
    assert centroid(sheet.wavelength, sheet.response) == pytest.approx(600e-9 + shift, abs=0.05e-9)
    assert np.allclose(np.diff(sheet.wavelength), 10e-9)  # sampled every 10 nm
    # the width changes by the recorded factor: the sheet's rms width = unit's × (1 + change), smoothing adds
    # (FWHM 10 nm)² / (8 ln 2) in quadrature, the 10 nm sampling ~ step²/12
    w_unit = 25e-9 * (1 + rec["deviation"]["width_change"])
    expect = np.sqrt(w_unit**2 + (10e-9) ** 2 / (8 * np.log(2)) + (10e-9) ** 2 / 12)
    assert rec["given"]["rms_width_nm"] * 1e-9 == pytest.approx(expect, rel=0.02)


def test_oracle_gives_the_truth_itself():
    k = LabKnowledge(seed=3, oracle=True)
    bands = load_band_set("rgb_raytrix")
    for ch in bands.channels:
        nom = k.datasheet_channel(ch)
        assert np.array_equal(nom.wavelength, ch.wavelength) and np.array_equal(nom.response, ch.response)
    assert k.stage_angle_deg(37.3, plate="p") == 37.3
    assert k.soot_alpha_assumed(1.0) == 1.0
    T = np.array([1073.15, 1173.15])
    assert np.array_equal(k.calibrator_setpoints_K(T), T)
    mat = material_from_dict("silver_painted_copper")
    lam = np.linspace(1.0e-6, 1.6e-6, 7)
    table = k.emissivity_table(mat, lam)
    assert np.array_equal(table.emissivity, directional_emissivity(mat, lam[:, None], np.cos(table.angle)[None, :]))
    assert all(r["source"].startswith("oracle") for r in k.records.values())


def test_lab_inputs_differ_from_the_truth_and_are_reproducible():
    a, b, c = LabKnowledge(seed=1), LabKnowledge(seed=1), LabKnowledge(seed=2)
    ch = load_band_set("ingaas").channels[0]
    na, nb, nc = (k.datasheet_channel(ch) for k in (a, b, c))
    assert np.array_equal(na.response, nb.response) and not np.array_equal(na.response, nc.response)
    assert not (na.wavelength.size == ch.wavelength.size and np.array_equal(na.response, ch.response))
    assert a.soot_alpha_assumed(1.0) == HOTTEL_BROUGHTON_ALPHA
    T = np.array([573.15, 623.15, 673.15])
    assert not np.array_equal(a.calibrator_setpoints_K(T), T)
    json.dumps(a.record())  # the record is JSON


def test_setpoints_stay_within_the_controller_accuracy_and_do_not_depend_on_their_company():
    """±0.25 % of the Celsius reading (one systematic factor) plus a 0.1 K repeatability drawn per temperature:
    the set-point typed for 1123.15 K is the same whichever other set-points are recorded, in whatever order."""
    k = LabKnowledge(seed=5, setpoint_accuracy_pct=0.25, setpoint_repeatability_K=0.1)
    T = np.linspace(800.0, 1300.0, 11)
    given = k.calibrator_setpoints_K(T)
    e = k.records["setpoints calibrator"]["deviation"]["systematic_rel_degC"]
    assert abs(e) <= 0.0025
    np.testing.assert_allclose(given, 273.15 + (T - 273.15) * (1 + e), atol=5 * 0.1)  # 5σ of the repeatability
    one = LabKnowledge(seed=5).calibrator_setpoints_K([1123.15])
    many = LabKnowledge(seed=5).calibrator_setpoints_K([1273.15, 1123.15, 1073.15])
    assert one[0] == many[1]
    fixed = LabKnowledge(seed=5, setpoint_error_pct=0.5, setpoint_repeatability_K=0.0).calibrator_setpoints_K([1273.15])
    assert fixed[0] == pytest.approx(273.15 + 1000.0 * 1.005)


def test_fixed_band_deviation_is_the_recorded_one():
    """A fixed shift and width change move the sheet's centroid and width by exactly what is recorded."""
    k = LabKnowledge(seed=0, band_shift_nm=5.0, band_width_change=0.2)
    band = gaussian_band(600e-9, 25e-9)
    sheet = k.datasheet_channel(band)
    rec = k.records["band X"]
    assert rec["deviation"] == {"centre_shift_nm": 5.0, "width_change": 0.2}
    assert centroid(sheet.wavelength, sheet.response) == pytest.approx(605e-9, abs=0.05e-9)
    expect = np.sqrt((25e-9 * 1.2) ** 2 + (10e-9) ** 2 / (8 * np.log(2)) + (10e-9) ** 2 / 12)
    assert rec["given"]["rms_width_nm"] * 1e-9 == pytest.approx(expect, rel=0.02)


def test_stage_angle_carries_one_mounting_error_per_plate_and_a_setting_error_per_angle():
    k = LabKnowledge(seed=11, angle_resolution_deg=1.0, mounting_sigma_deg=0.5)
    truth = np.arange(10.0, 61.0, 7.5)
    readings = np.array([k.stage_angle_deg(a, plate="silver", label=f"a{a}") for a in truth])
    mount = k._mounting["silver"]
    setting = truth - mount - readings
    assert np.all(np.abs(setting) <= 0.5)  # within half a graduation
    assert np.all(readings != truth) and len(set(np.round(setting, 9))) == truth.size  # one draw per angle
    fixed = LabKnowledge(seed=11, mounting_error_deg=2.0, angle_resolution_deg=1e-9)
    assert fixed.stage_angle_deg(40.0, plate="p") == pytest.approx(38.0, abs=1e-6)


def test_reflectometer_table_is_one_minus_measured_reflectance_at_its_nodes():
    """At the accessory's nodes (10°–80°, 4 wavelengths) ε_lab = ε_true − Δρ exactly; between them, interpolated."""
    k = LabKnowledge(seed=4, reflectance_sigma=0.01)
    mat = material_from_dict("silver_painted_copper")
    lam = np.linspace(1.0e-6, 1.6e-6, 4)  # the 4 measured wavelengths are the table's own here
    table = k.emissivity_table(mat, lam, name="silver")
    d_rho = k.records["emissivity silver"]["deviation"]["reflectance_error"]
    for deg in (10.0, 30.0, 50.0, 80.0):
        j = int(np.argmin(np.abs(np.rad2deg(table.angle) - deg)))
        exact = directional_emissivity(mat, lam, np.cos(np.deg2rad(deg)))
        np.testing.assert_allclose(table.emissivity[:, j], exact - d_rho, atol=1e-12)


def test_grey_maker_value_and_bad_settings():
    k = LabKnowledge(seed=0)
    mat = material_from_dict("flat_blackbody")
    table = k.emissivity_table(mat, np.linspace(1e-6, 1.6e-6, 5), name="bb")
    rec = k.records["emissivity bb"]
    assert np.allclose(table.emissivity, rec["given"], rtol=0, atol=1e-12)  # the record keeps 12 decimals
    assert rec["truth"] == 0.97 and rec["given"] != 0.97
    with pytest.raises(ValueError, match="unknown key"):
        LabKnowledge.from_params({"band_shift": 2.0})
    with pytest.raises(TypeError, match="mounting_sigma_deg"):  # a string is never a number
        LabKnowledge.from_params({"mounting_sigma_deg": "0.5"})
    with pytest.raises(ValueError, match="angle_resolution_deg must be > 0"):
        LabKnowledge.from_params({"angle_resolution_deg": 0.0})


def test_registration_board_placement_error_is_a_small_rigid_motion_and_the_oracle_is_exact():
    M = np.eye(4)
    M[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    M[:3, 3] = [0.01, -0.02, 0.03]
    np.testing.assert_array_equal(LabKnowledge(oracle=True).registration_board_to_world(M), M)
    k = LabKnowledge(seed=3, registration_angle_sigma_deg=0.2, registration_position_sigma_mm=0.3)
    B = k.registration_board_to_world(M, board="jig")
    np.testing.assert_array_equal(
        B,
        LabKnowledge(
            seed=3, registration_angle_sigma_deg=0.2, registration_position_sigma_mm=0.3
        ).registration_board_to_world(M, board="jig"),
    )
    R = B[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) > 0
    angle = np.degrees(np.arccos((np.trace(R @ M[:3, :3].T) - 1) / 2))
    shift = np.linalg.norm(B[:3, 3] - M[:3, 3]) * 1e3
    rec = k.record()["inputs"]["registration jig"]
    assert 0 < angle < 5 * 0.2 * np.sqrt(3) and 0 < shift < 5 * 0.3 * np.sqrt(3)
    assert abs(rec["deviation"]["angle_deg"] - angle) < 1e-9 and abs(rec["deviation"]["shift_mm"] - shift) < 1e-9
    assert not np.array_equal(B, LabKnowledge(seed=4).registration_board_to_world(M, board="jig"))
    # the turn is Rz Ry Rx of the recorded angles (about the world's x, then y, then z), built here by hand
    ax, ay, az = np.radians(rec["given"]["angles_deg"])  # recorded to 12 digits
    Rx = np.array([[1, 0, 0], [0, np.cos(ax), -np.sin(ax)], [0, np.sin(ax), np.cos(ax)]])
    Ry = np.array([[np.cos(ay), 0, np.sin(ay)], [0, 1, 0], [-np.sin(ay), 0, np.cos(ay)]])
    Rz = np.array([[np.cos(az), -np.sin(az), 0], [np.sin(az), np.cos(az), 0], [0, 0, 1]])
    np.testing.assert_allclose(R, Rz @ Ry @ Rx @ M[:3, :3], atol=1e-11)


def test_fixed_deviations_that_leave_no_band_or_another_band_are_refused():
    """A width change of −90 % or less is refused when the knowledge is built (before any band is drawn); a fixed
    shift must stay below the band's FWHM (closed form for a Gaussian: 2√(2 ln 2) σ, to the table's 0.5 nm step),
    at the parameter check (:func:`check_band_shift`) and again when the data sheet is drawn."""
    with pytest.raises(ValueError, match=r"knowledge.band_width_change must be > -0.9 \[-\].*got -0.95"):
        LabKnowledge.from_params({"band_width_change": -0.95})
    LabKnowledge.from_params({"band_width_change": -0.5})
    band = gaussian_band(600e-9, 25e-9)
    assert band_shift_limit_nm(band) == pytest.approx(2 * np.sqrt(2 * np.log(2)) * 25.0, abs=1.0)
    check_band_shift(-50.0, (band,), "knowledge.band_shift_nm")
    with pytest.raises(ValueError, match=r"knowledge.band_shift_nm = 500.0 nm: a data-sheet shift must be smaller"):
        check_band_shift(500.0, (band,), "knowledge.band_shift_nm")
    with pytest.raises(ValueError, match="FWHM of band 'X'"):
        LabKnowledge(band_shift_nm=-60.0).datasheet_channel(band)
    assert LabKnowledge(band_shift_nm=500.0, oracle=True).datasheet_channel(band)  # the oracle draws nothing


def test_an_input_given_exactly_in_a_lab_run_is_listed_as_an_oracle_input():
    k = LabKnowledge(seed=0)
    k.exact_input("camera pose rgb", {"translation_m": [0.0, 0.3, 0.0]}, "a stand-in keeps it exact")
    rec = k.record()
    assert rec["oracle"] is False and rec["exact_inputs"] == ["camera pose rgb"]
    pose = rec["inputs"]["camera pose rgb"]
    assert pose["given"] == pose["truth"] and pose["source"].startswith("oracle: the truth itself")
    exact = LabKnowledge(oracle=True)
    exact.exact_input("camera pose rgb", 1.0, "x")
    assert exact.record()["exact_inputs"] == []  # an oracle run: every input is exact, none singled out
