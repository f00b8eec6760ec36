"""pyrosynth forward model: radiometry, spectra, Mitsuba plugins, cameras, sensors, dataset I/O.

Importing this package does nothing but define names; Mitsuba is imported (and its
variant set) only by :func:`pyrosynth.sim.mitsuba.variant.use_variant`.
"""
