"""File formats of the forward model's outputs: EXR (:mod:`~pyrosynth.sim.io.exr`), PNG previews
(:mod:`~pyrosynth.sim.io.png`) and provenance records (:mod:`~pyrosynth.sim.io.provenance`)."""
