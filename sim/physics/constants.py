"""Physical constants, decided once for the whole project.

All values are SI and come from :mod:`scipy.constants` (CODATA 2018, in which h, c
and k are exact).  The second radiation constant is the *exact* c₂ = hc/k
= 0.014387768775… m·K, not ITS-90's rounded 0.014388 m·K (the two differ by
1.6e-5 relative; the papers in ``shared/seeds`` print the rounded value).  Every
module — forward model and reconstruction alike — uses these, so a round trip
through them is exact.
"""

from __future__ import annotations

from scipy import constants as _sc

__all__ = ["H", "C", "K_B", "SIGMA", "C1L", "C2", "C2_ITS90"]

#: Planck constant h [J s].
H: float = _sc.h
#: Speed of light in vacuum c [m s⁻¹].
C: float = _sc.c
#: Boltzmann constant k [J K⁻¹].
K_B: float = _sc.k
#: Stefan–Boltzmann constant σ [W m⁻² K⁻⁴].
SIGMA: float = _sc.Stefan_Boltzmann
#: First radiation constant for spectral radiance, c₁L = 2hc² [W m² sr⁻¹].
C1L: float = 2.0 * H * C**2
#: Second radiation constant c₂ = hc/k [m K] (exact; see module docstring).
C2: float = H * C / K_B
#: ITS-90's conventional value of c₂ [m K], for reference only.
C2_ITS90: float = 0.014388
