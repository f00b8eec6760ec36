"""The image sensor: photons to electrons to DN (:mod:`~pyrosynth.sim.sensor.model`, EMVA 1288 terms) and
named sensor presets (:mod:`~pyrosynth.sim.sensor.presets`)."""
