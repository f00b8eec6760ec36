"""Sensor presets with the source of every number, and the ``sensor`` key of a camera table.

A camera table takes ``sensor = "ingaas_xeva_like"`` (a preset) or a table
``sensor = { preset = "ingaas_xeva_like", integration_time = 0.002, gain = 0.5 }``
(a preset with overrides; without ``preset`` every required parameter must be given).
Keys are the parameters of :class:`pyrosynth.sim.sensor.model.SensorModel`, in SI units.

Presets
-------
``ingaas_xeva_like``
    A TE-cooled 320 × 256 InGaAs focal-plane array of the Xenics Xeva-1.7-320 class, the
    camera of the stereo-NIR paper (§6: "a Xenics NIR camera").  Format, 30 µm pitch and a
    14-bit ADC follow that class's datasheets; full well (tens of ke⁻ in the high-gain
    mode of a CTIA read-out), read noise (tens to ~100 e⁻) and dark current (≈ 5 nA/cm² at
    room temperature, i.e. ~3e5 e⁻/s for a 30 µm pixel, divided by ~6 for TE cooling) are
    typical values of InGaAs FPAs of this class, not one datasheet's figures.  Defect
    fractions match the ">99 % operability" such cameras quote; the column striping and its
    growth with integration time reproduce the "vertical active striping" the paper reports
    (§4.1), with amplitudes chosen so it is clearly visible at 10 ms.
``cmos_rgb_plenoptic``
    The RGB sensor behind the focused plenoptic camera (issue 4; the calibration paper's
    4384 × 6576 sensor of 5.5 µm pixels, the light-field paper's Raytrix R8 class): Bayer RGGB,
    12 bit, 20 ke⁻ full well and ~10 e⁻ read noise as EMVA 1288 data sheets of 5.5 µm
    global-shutter CMOS sensors and the KAI-29050-class sensor of that format list; dark
    current, DSNU and PRNU are typical EMVA 1288 values (tens of e⁻/s, ~1 % PRNU).  The
    f-number is the light-field paper's f/1.4 main lens (its MLA is F/2.8).  Shot noise above
    1000 e⁻ is drawn from the normal approximation (``poisson_threshold``) so that a 29 Mpx
    frame takes about a second; set ``poisson_threshold = inf`` for exact Poisson.
``raytrix_r8_lightfield``
    The light-field paper's camera as its Table 1 shows it (issue 12): the paper's 2.24 µm
    pixels behind its F/2.8 micro-lens array (the main lens's stop is matched to it), 0.3 ms,
    with the band set ``rgb_raytrix_nir`` (no IR-cut filter; see its header) and the processing
    of an 8-bit camera output: white-balance gains per channel, a power law with a soft
    shoulder (``power_clip``) and a black-level pedestal, delivered as 8-bit grey values.
    Full well (12 ke⁻), 3 e⁻ read noise and the 12-bit ADC are typical of 2–2.5 µm CMOS pixels;
    dark current, DSNU and PRNU as ``cmos_rgb_plenoptic``.  ``channel_gains``, ``gamma``,
    ``clip_knee`` and ``offset`` are fitted to Table 1 by ``docs/fits/lightfield_table1.py``
    (rerun it after changing any of these or the band set); the validation case
    ``lightfield_table1`` checks the rendered, noisy grey values against Table 1.
"""

from __future__ import annotations

from typing import Any

from pyrosynth.scenes.checks import InputTypeError
from pyrosynth.sim.sensor.model import SensorModel

__all__ = ["SENSOR_PRESETS", "sensor_preset", "sensor_from_table"]

_INGAAS = dict(
    pixel_pitch=30e-6,
    integration_time=2e-5,
    f_number=2.8,
    optics_transmittance=0.9,
    full_well=40_000.0,
    read_noise=60.0,
    dark_current=5.0e4,
    dark_current_nonuniformity=1.0e4,
    prnu=0.015,
    gain=0.38,
    bit_depth=14,
    offset=400.0,
    dead_pixel_fraction=0.002,
    stuck_pixel_fraction=0.001,
    striping_offset=5.0,
    striping_rate=5.0e3,
    fixed_pattern_seed=1,
    source=(
        "Xenics Xeva-1.7-320-class InGaAs FPA: 320x256, 30 um pitch, 14-bit (class datasheets); full well, "
        "read noise, dark current, DSNU, PRNU typical of TE-cooled InGaAs with CTIA read-out (high gain); "
        "defects ~99.7 % operability; column striping after the stereo-NIR paper section 4.1"
    ),
)

_CMOS_RGB = dict(
    pixel_pitch=5.5e-6,
    integration_time=3e-4,
    f_number=1.4,
    optics_transmittance=0.85,
    full_well=20_000.0,
    read_noise=10.0,
    dark_current=30.0,
    dark_current_nonuniformity=10.0,
    prnu=0.01,
    gain=0.2,
    bit_depth=12,
    offset=64.0,
    dead_pixel_fraction=1e-5,
    stuck_pixel_fraction=1e-5,
    striping_offset=0.0,
    striping_rate=0.0,
    bayer="RGGB",
    fixed_pattern_seed=2,
    poisson_threshold=1000.0,
    source=(
        "5.5 um RGB sensor of the focused plenoptic camera (4384x6576, calibration paper): 20 ke- full well, "
        "~10 e- read noise, 12 bit as in EMVA 1288 datasheets of 5.5 um global-shutter CMOS / KAI-29050-class "
        "sensors; dark current, DSNU, PRNU typical EMVA 1288 values; f/1.4 and 0.3 ms from the light-field paper"
    ),
)

_LIGHTFIELD = dict(
    pixel_pitch=2.24e-6,
    integration_time=3e-4,
    f_number=2.8,
    optics_transmittance=0.85,
    full_well=12_000.0,
    read_noise=3.0,
    dark_current=30.0,
    dark_current_nonuniformity=10.0,
    prnu=0.01,
    gain=4095.0 / 12_000.0,
    bit_depth=12,
    output_bit_depth=8,
    offset=296.7,
    bayer="RGGB",
    fixed_pattern_seed=3,
    poisson_threshold=1000.0,
    response="power_clip",
    gamma=1.379,
    clip_knee=0.495,
    channel_gains=(1.607, 1.380, 2.366),
    source=(
        "light-field paper (Raytrix R8 class): 2.24 um pixels, F/2.8 MLA, 0.3 ms, 8-bit grey values (Table 1); "
        "12 ke- full well, 3 e- read noise, 12-bit ADC typical of 2-2.5 um CMOS pixels; white balance, power law, "
        "soft clip and black level fitted to Table 1 by docs/fits/lightfield_table1.py"
    ),
)

#: Preset name → SensorModel parameters (SI).
SENSOR_PRESETS: dict[str, dict[str, Any]] = {
    "ingaas_xeva_like": _INGAAS,
    "cmos_rgb_plenoptic": _CMOS_RGB,
    "raytrix_r8_lightfield": _LIGHTFIELD,
}


def sensor_preset(name: str, **overrides: Any) -> SensorModel:
    """The preset ``name`` with parameter ``overrides`` (SI units)."""
    if name not in SENSOR_PRESETS:
        raise ValueError(f"unknown sensor preset {name!r}; presets are {sorted(SENSOR_PRESETS)}")
    return SensorModel(name=name, **{**SENSOR_PRESETS[name], **overrides})


def sensor_from_table(value: Any, where: str) -> SensorModel:
    """A sensor from a camera table's ``sensor`` value (a preset name or a table of parameters)."""
    if isinstance(value, str):
        return sensor_preset(value)
    if not isinstance(value, dict):
        raise InputTypeError(f"{where}.sensor must be a preset name {sorted(SENSOR_PRESETS)} or a table; got {value!r}")
    t = dict(value)
    preset = t.pop("preset", None)
    allowed = {f for f in SensorModel.__dataclass_fields__ if not f.startswith("_")}
    unknown = sorted(set(t) - allowed)
    if unknown:
        raise ValueError(f"{where}.sensor: unknown key(s) {unknown}; allowed keys are {sorted(allowed | {'preset'})}")
    if preset is None:
        import dataclasses

        required = {
            f.name
            for f in dataclasses.fields(SensorModel)
            if f.init and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        }
        missing = sorted(required - set(t))
        if missing:
            raise ValueError(
                f"{where}.sensor: missing key(s) {missing} (or give preset = one of {sorted(SENSOR_PRESETS)})"
            )
        return SensorModel(**t)
    if not isinstance(preset, str):
        raise InputTypeError(f"{where}.sensor.preset must be a preset name {sorted(SENSOR_PRESETS)}; got {preset!r}")
    return sensor_preset(preset, **t)
