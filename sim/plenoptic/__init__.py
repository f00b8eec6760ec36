"""The focused plenoptic camera: parameters and presets (:mod:`~pyrosynth.sim.plenoptic.optics`), exact ray
geometry (:mod:`~pyrosynth.sim.plenoptic.geometry`), the camera object (:mod:`~pyrosynth.sim.plenoptic.camera`) and its
per-camera products (:mod:`~pyrosynth.sim.plenoptic.products`).
"""
