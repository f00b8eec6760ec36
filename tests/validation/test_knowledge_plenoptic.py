"""LabKnowledge.plenoptic_datasheet: the data sheet of a plenoptic camera, exact where makers are, deviating by the
documented sizes elsewhere, exact in the oracle run; recon's PlenopticDatasheet reads it."""

from __future__ import annotations

import numpy as np
import pytest

from pyrosynth.recon.plenoptic_calibration import PlenopticDatasheet
from pyrosynth.sim.plenoptic.optics import PlenopticOptics, preset_parameters
from pyrosynth.validation.knowledge import PLENOPTIC_DATASHEET_SIGMA, LabKnowledge


def optics():
    return PlenopticOptics(**preset_parameters("raytrix_r8_like"))


def test_oracle_datasheet_is_the_truth():
    o = optics()
    k = LabKnowledge(seed=3, oracle=True)
    d = k.plenoptic_datasheet(o, camera="rgb")
    assert d["mla_pitch"] == o.p and d["f_MLA"] == list(o.f_MLA) and d["f_main"] == o.f_main
    assert d["f_number"] == pytest.approx(o.f_main / o.D)
    assert PlenopticDatasheet.from_dict(d).resolution == o.resolution
    assert k.record()["inputs"]["plenoptic data sheet rgb"]["source"].startswith("oracle")


def test_lab_datasheet_deviates_by_the_stated_sizes():
    """Over 400 seeds the relative deviations have the documented σ (to ±15 %: the standard error of a
    standard deviation from 400 draws is 3.5 %, rounding adds up to 1e-4 relative) and zero mean."""
    o = optics()
    dev = {"mla_pitch": [], "f_MLA": [], "f_main": [], "f_number": []}
    for seed in range(400):
        d = LabKnowledge(seed=seed).plenoptic_datasheet(o)
        assert d["pixel_pitch"] == o.pixel_pitch and d["resolution"] == list(o.resolution)
        assert d["mla_layout"] == o.mla_layout and len(d["f_MLA"]) == 3
        dev["mla_pitch"].append(o.p / d["mla_pitch"] - 1)
        dev["f_MLA"].append(o.f_MLA[0] / d["f_MLA"][0] - 1)
        dev["f_main"].append(o.f_main / d["f_main"] - 1)
        dev["f_number"].append(d["f_number"] / (o.f_main / o.D) - 1)
    sig = PLENOPTIC_DATASHEET_SIGMA
    for key, s in (("mla_pitch", sig["mla_pitch"]), ("f_MLA", sig["f_MLA"]), ("f_main", sig["f_main"])):
        assert np.std(dev[key]) == pytest.approx(s, rel=0.15), key
        assert abs(np.mean(dev[key])) < 4 * s / np.sqrt(400), key
    # the f-number is stated to two digits (2.8 -> 2.6-3.0): its scatter is the stop's 3 % plus that rounding
    assert 0.02 < np.std(dev["f_number"]) < 0.05
