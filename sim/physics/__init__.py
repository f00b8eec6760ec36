"""Physical laws on arrays: constants, Planck radiometry, Fresnel, material emissivity, spectral bands and their
quadrature, light-source spectra.

The lowest layer of :mod:`pyrosynth.sim`: it imports numpy/scipy and :mod:`pyrosynth.scenes` (the material and light
records it evaluates), never Mitsuba or another part of ``sim``. :mod:`pyrosynth.recon` may import these laws.
"""
