"""pyrosynth's Mitsuba plugins, registered explicitly after ``mi.set_variant``.

=================  ==========  ===============================================
name               kind        what
=================  ==========  ===============================================
``thermal``        emitter     ε(λ, θ) B_λ(T(u, v)) on a surface
``kirchhoff``      BSDF        reflection 1 − ε of the same material
``emissive_grid``  medium      gridded T and κ (or soot f_v), held for the integrator
``thermal_transfer`` integrator  emission–absorption transfer + surfaces + lamps, band quadrature
``lamp``           emitter     point / directional lamp with a spectral shape (nested in the integrator)
``pattern_projector`` emitter  pinhole pattern projector, e.g. a 940 nm LED (nested in the integrator)
``plenoptic``      sensor      focused plenoptic camera (see :mod:`pyrosynth.sim.mitsuba.plugins.plenoptic_sensor`)
``distorted_pinhole`` sensor  OpenCV pinhole + lens distortion (see :mod:`pyrosynth.sim.mitsuba.plugins.distorted_pinhole`)
=================  ==========  ===============================================

Call :func:`pyrosynth.sim.mitsuba.variant.use_variant`, which sets the variant and calls
:func:`register_all`; the classes of the current variant are then in
:data:`CLASSES`.
"""

from __future__ import annotations

__all__ = ["register_all", "CLASSES"]

#: Plugin classes of the variant registered last, by role.
CLASSES: dict[str, type] = {}


def register_all() -> dict[str, type]:
    """Define the plugin classes for the current variant and register them with Mitsuba."""
    import mitsuba as mi

    from pyrosynth.sim.mitsuba.plugins.distorted_pinhole import make_distorted_pinhole
    from pyrosynth.sim.mitsuba.plugins.emissive_grid import make_emissive_grid
    from pyrosynth.sim.mitsuba.plugins.kirchhoff_bsdf import make_kirchhoff_bsdf
    from pyrosynth.sim.mitsuba.plugins.lamp_emitter import make_lamp_emitter
    from pyrosynth.sim.mitsuba.plugins.plenoptic_sensor import make_plenoptic_sensor
    from pyrosynth.sim.mitsuba.plugins.projector_emitter import make_projector_emitter
    from pyrosynth.sim.mitsuba.plugins.thermal_emitter import make_thermal_emitter
    from pyrosynth.sim.mitsuba.plugins.thermal_integrator import make_thermal_integrator

    emitter = make_thermal_emitter()
    bsdf = make_kirchhoff_bsdf()
    grid = make_emissive_grid()
    lamp = make_lamp_emitter()
    projector = make_projector_emitter()
    integrator = make_thermal_integrator(emitter, bsdf, grid, (lamp, projector))
    mi.register_emitter("thermal", lambda props: emitter(props))
    mi.register_emitter("lamp", lambda props: lamp(props))
    mi.register_emitter("pattern_projector", lambda props: projector(props))
    mi.register_bsdf("kirchhoff", lambda props: bsdf(props))
    mi.register_medium("emissive_grid", lambda props: grid(props))
    mi.register_integrator("thermal_transfer", lambda props: integrator(props))
    distorted = make_distorted_pinhole()
    mi.register_sensor("distorted_pinhole", lambda props: distorted(props))
    plenoptic = make_plenoptic_sensor()
    mi.register_sensor("plenoptic", lambda props: plenoptic(props))
    CLASSES.update(
        emitter=emitter,
        bsdf=bsdf,
        grid=grid,
        integrator=integrator,
        lamp=lamp,
        projector=projector,
        distorted_pinhole=distorted,
        sensor=plenoptic,
    )
    return dict(CLASSES)
