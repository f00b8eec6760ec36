"""An emissivity error that would push ε above 1 (issue 16): refused when the suite or ablation loads, in one line;
the lab's own table saturating at 1 is recorded in its provenance, never silently."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _cli import run_cli as cli

from pyrosynth.scenes.material_presets import material_preset
from pyrosynth.validation.ablation import load_ablation
from pyrosynth.validation.cases.plates import emissivity_table

ROOT = Path(__file__).resolve().parents[2]

SPEC = """[ablation]
name = "eps"
suite = "default"
case = "plates_angle"
[[factor]]
key = "emissivity_error"
values = [{values}]
"""


def test_an_error_pushing_epsilon_above_1_is_refused_at_load(tmp_path):
    spec = tmp_path / "eps.toml"
    spec.write_text(SPEC.format(values="0.0, 0.05"))
    # the flat blackbody plate: ε = 0.97 (grey, isotropic), so 1 / 0.97 - 1 = +0.03093 is the most it admits
    with pytest.raises(
        ValueError, match=r"plate 'blackbody' \(max ε 0.97\) to 1.018 > 1; the largest error it admits is \+0.03093"
    ):
        load_ablation(spec)
    spec.write_text(SPEC.format(values="-0.1, 0.03"))
    assert load_ablation(spec).factors == (("emissivity_error", (-0.1, 0.03)),)
    spec.write_text(SPEC.format(values="0.1"))
    r = cli("ablate", str(spec), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "emissivity_error = 0.1" in r.stderr
    assert not (tmp_path / "o").exists()


def test_a_suite_with_such_an_error_is_refused_too(tmp_path):
    from pyrosynth.validation.suite import load_suite

    doc = (ROOT / "validation/suites/default.toml").read_text()
    start = doc.index('name = "plates_angle"')
    at = doc.index("[case.params]\n", start) + len("[case.params]\n")
    suite = tmp_path / "s.toml"
    suite.write_text(doc[:at] + "emissivity_error = 0.1\n" + doc[at:])  # the plates_angle case, +10 % table error
    with pytest.raises(ValueError, match=r"case 'plates_angle'.params.emissivity_error = 0.1 \(relative\)"):
        load_suite(suite)


def test_a_saturating_lab_table_says_so():
    material = material_preset("flat_blackbody")
    lam = np.linspace(0.9e-6, 1.7e-6, 5)
    below = emissivity_table(material, lam, error=-0.1, name="bb")
    assert "saturated" not in below.provenance and np.allclose(below.emissivity, 0.97 * 0.9)
    over = emissivity_table(material, lam, error=0.05, name="bb")  # what a lab table reading high could meet
    assert "saturated at 1 in 100 % of the table (max ε(1 + error) 1.0185)" in over.provenance
    assert np.all(over.emissivity == 1.0)
