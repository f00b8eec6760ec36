"""pyrosynth: physically based synthetic data and validation for 3D radiation thermometry.

The repository root is this package (``pyproject.toml`` maps it), so its four parts keep their
folders at the top level of the checkout:

=========================  ================================================================
``pyrosynth.scenes``       what exists in the world, SI units, no rendering
``pyrosynth.sim``          the forward model: physics laws, cameras, plenoptic optics, sensor,
                           the Mitsuba adapter and plugins, ground truth
``pyrosynth.recon``        the algorithm under test: lab files in, geometry and temperature out;
                           imports only :mod:`pyrosynth.sim.physics`
``pyrosynth.validation``   sim -> recon -> scores: cases, suites, reports, ablations, datasets,
                           calibration sessions, render jobs, the ``pyrosynth`` command
=========================  ================================================================

Importing :mod:`pyrosynth` defines ``__version__`` and nothing else (no Mitsuba, no output).
"""

from importlib import metadata as _metadata

try:
    __version__: str = _metadata.version("pyrosynth")
except _metadata.PackageNotFoundError:  # a checkout that was never installed
    __version__ = "0+unknown"

__all__ = ["__version__"]
