"""Ground truth from the forward model: per-pixel surface truth (:mod:`~pyrosynth.sim.truth.surface`), the
emission-weighted line-of-sight truth of volumes (:mod:`~pyrosynth.sim.truth.volume`), and the per-camera products
(raw frame, sensor truth) written next to a render (:mod:`~pyrosynth.sim.truth.camera_products`).
"""
