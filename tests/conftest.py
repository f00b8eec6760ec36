"""Shared fixtures: Mitsuba with the project's variant and plugins, set up once per session."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def mi():
    """The ``mitsuba`` module with ``llvm_ad_spectral`` set and pyrosynth's plugins registered."""
    from pyrosynth.sim.mitsuba.variant import use_variant

    return use_variant("llvm_ad_spectral")
