"""Raw-frame clean-up of the stereo-NIR paper, section 4.1: dead pixels and active striping.

Dead (and stuck) pixels
    "Dead pixels are removed by acquiring many images of scenes of varying intensities
    and calculating the variance for each pixel location across this series of images.
    Clustering shows two distinct groups of high and low variance pixels."  A working
    pixel follows the scene, so its temporal variance is large; a dead or stuck one does
    not.  :func:`dead_pixel_mask` clusters log₁₀ of the variance into two groups with the
    exact 1-D two-means split (Otsu's criterion: the threshold maximising the
    between-class variance, found over all sorted split points) and flags the low group —
    but only when the groups are really distinct: the split is accepted when the two
    group medians are at least ``min_separation`` (default 100×, two decades of
    variance) apart and the low group is the smaller one; otherwise no pixel is flagged.
    The high group is split again the same way until a split is refused, because dead
    pixels that still carry read noise and stuck pixels with no variance at all are two
    low clusters, and one split may separate only the lowest.  This assumes the live
    pixels' variances span less than ``min_separation`` (uniform scenes, as the paper's).  :func:`restore_pixels` then fills
    flagged pixels by proximity interpolation: each pass gives every flagged pixel with
    at least one valid 8-neighbour the mean of its valid 8-neighbours, until all are
    filled (exact for an image that is linear in row and column where all 8 neighbours
    are valid).

Active striping
    "Active striping is removed by acquiring a series of dark images with increasing
    integration time.  For each pixel location, a polynomial is computed that represents
    the noise image's pixel value [versus] the integration time ... given a raw camera
    frame and its integration time, the noise image can be computed and subtracted."
    :func:`fit_dark_model` fits, per pixel and in one vectorised least-squares solve, a
    polynomial of the dark value against integration time; :meth:`DarkModel.dark_frame`
    evaluates it for a frame's integration time (give it to :class:`pyrosynth.recon.lab_data.Frame`
    as ``dark``, or use :meth:`DarkModel.subtract`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.recon._checks import describe, finite_array, frozen_array, positive_array, positive_scalar

__all__ = ["temporal_variance", "dead_pixel_mask", "restore_pixels", "DarkModel", "fit_dark_model", "demosaic_bilinear"]


def _stack(frames: ArrayLike, name: str, min_frames: int) -> NDArray[np.float64]:
    a = finite_array(frames, name, "DN")
    if a.ndim != 3 or a.shape[0] < min_frames:
        raise ValueError(f"{name} must have shape (n_frames >= {min_frames}, rows, cols) [DN]; got shape {a.shape}")
    return a


def temporal_variance(frames: ArrayLike) -> NDArray[np.float64]:
    """Per-pixel variance over a frame series [DN²], shape (rows, cols).

    Parameters
    ----------
    frames : array_like (n_frames, rows, cols)  Raw frames of scenes of varying intensity [DN].
    """
    return _stack(frames, "frames", 2).var(axis=0)


def _two_means_split(v: NDArray[np.float64]) -> tuple[float, NDArray[np.bool_]]:
    """Otsu/two-means split of 1-D values: (threshold, mask of the low group)."""
    s = np.sort(v)
    n = s.size
    c = np.cumsum(s)
    k = np.arange(1, n)  # low group = s[:k]
    mean_lo = c[:-1] / k
    mean_hi = (c[-1] - c[:-1]) / (n - k)
    between = k * (n - k) * (mean_hi - mean_lo) ** 2
    # split only between distinct values
    between[s[1:] == s[:-1]] = -np.inf
    best = int(np.argmax(between))
    thr = 0.5 * (s[best] + s[best + 1])
    return thr, v <= thr


def dead_pixel_mask(frames: ArrayLike, *, min_separation: float = 100.0) -> NDArray[np.bool_]:
    """Dead/stuck pixels: the low cluster of per-pixel temporal variance (stereo-NIR §4.1).

    Parameters
    ----------
    frames : array_like (n_frames, rows, cols)  >= 3 raw frames of scenes of varying intensity [DN].
    min_separation : float  Least ratio of the two clusters' median variances for the split to be
                            accepted [-], > 1; below it no pixel is flagged.

    Returns
    -------
    ndarray of bool (rows, cols)  True at dead or stuck pixels.
    """
    sep = positive_scalar(min_separation, "min_separation", "-")
    if sep <= 1:
        raise ValueError(f"min_separation must be > 1 (a variance ratio); got {sep!r}")
    var = _stack(frames, "frames", 3).var(axis=0)
    mask = np.zeros(var.shape, dtype=bool)
    top = var.max()
    if not top > 0:
        return mask  # nothing varies: no information to separate dead from live pixels
    # floor below which variances count as zero (stuck pixels give exactly 0): 1e-12 of the largest
    logv = np.log10(np.maximum(var, top * 1e-12)).reshape(-1)
    flagged = np.zeros(logv.shape, dtype=bool)
    rest = np.ones(logv.shape, dtype=bool)
    # split the remaining (high) group again while its two clusters are distinct: dead pixels
    # with read noise and stuck pixels with no variance at all form two low clusters of their own
    while np.unique(logv[rest]).size >= 2:
        _, low = _two_means_split(logv[rest])
        lo_med, hi_med = np.median(logv[rest][low]), np.median(logv[rest][~low])
        if hi_med - lo_med < np.log10(sep) or low.sum() > (~low).sum():
            break
        idx = np.flatnonzero(rest)[low]
        flagged[idx] = True
        rest[idx] = False
    return flagged.reshape(var.shape)


def restore_pixels(image: ArrayLike, mask: ArrayLike) -> NDArray[np.float64]:
    """Fill masked pixels by proximity interpolation (mean of valid 8-neighbours, repeated inwards).

    Parameters
    ----------
    image : array_like (rows, cols) or (..., rows, cols)  Image(s) [any unit]; masked values are ignored.
    mask : array_like of bool (rows, cols)                 True where a pixel must be restored.

    Returns
    -------
    ndarray  Same shape as ``image`` with the masked pixels replaced [same unit].
    """
    img = np.array(image, dtype=float)
    m = np.asarray(mask)
    if m.dtype != bool:
        raise TypeError(f"mask must be boolean; got dtype {m.dtype}")
    if img.ndim < 2 or m.shape != img.shape[-2:]:
        raise ValueError(f"mask of shape {m.shape} does not match image of shape {img.shape} (rows, cols last)")
    if m.all():
        raise ValueError("mask flags every pixel; nothing to interpolate from")
    valid = ~m
    img[..., m] = 0.0
    while not valid.all():
        vp = np.pad(valid, 1)
        ip = np.pad(img * valid, [(0, 0)] * (img.ndim - 2) + [(1, 1), (1, 1)])
        rows, cols = valid.shape
        count = np.zeros(valid.shape)
        total = np.zeros(img.shape)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == 0 and dc == 0:
                    continue
                sl = (slice(1 + dr, 1 + dr + rows), slice(1 + dc, 1 + dc + cols))
                count += vp[sl]
                total += ip[(..., *sl)]
        fill = ~valid & (count > 0)
        img[..., fill] = total[..., fill] / count[fill]
        valid = valid | fill
    return img


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class DarkModel:
    """Per-pixel dark signal as a polynomial of integration time: D(t) = Σ_k c_k (t/t_s)^k.

    Parameters
    ----------
    coefficients : ndarray (degree + 1, rows, cols)  c_k [DN].
    time_scale : float                                t_s [s] (the longest dark exposure).
    time_range : (float, float)                       Integration times of the dark series [s].
    """

    coefficients: NDArray[np.float64]
    time_scale: float
    time_range: tuple[float, float]

    def __post_init__(self) -> None:
        c = frozen_array(self.coefficients, "coefficients", "DN", 3)
        object.__setattr__(self, "coefficients", c)
        object.__setattr__(self, "time_scale", positive_scalar(self.time_scale, "time_scale", "s"))

    @property
    def degree(self) -> int:
        """Polynomial degree [-]."""
        return self.coefficients.shape[0] - 1

    def dark_frame(self, integration_time: float) -> NDArray[np.float64]:
        """Predicted dark frame [DN], shape (rows, cols), at ``integration_time`` [s].

        Raises ValueError beyond 1.5× the dark series' longest time (a polynomial extrapolates badly).
        """
        t = positive_scalar(integration_time, "integration_time", "s")
        if t > 1.5 * self.time_range[1]:
            raise ValueError(
                f"integration_time {t!r} s is beyond 1.5× the longest dark exposure {self.time_range[1]!r} s; "
                "record darks up to this exposure"
            )
        x = t / self.time_scale
        return np.tensordot(x ** np.arange(self.degree + 1), self.coefficients, axes=1)

    def subtract(self, frame: ArrayLike, integration_time: float) -> NDArray[np.float64]:
        """``frame`` [DN] minus the predicted dark at ``integration_time`` [s] [DN]."""
        f = finite_array(frame, "frame", "DN")
        if f.shape[-2:] != self.coefficients.shape[1:]:
            raise ValueError(f"frame of shape {f.shape} does not match the dark model's {self.coefficients.shape[1:]}")
        return f - self.dark_frame(integration_time)


def fit_dark_model(dark_frames: ArrayLike, integration_time: ArrayLike, *, degree: int = 2) -> DarkModel:
    """Fit a per-pixel polynomial of dark signal against integration time (one least-squares solve).

    Parameters
    ----------
    dark_frames : array_like (n, rows, cols)  Dark frames [DN] (frames at one time may repeat).
    integration_time : array_like (n,)         Their integration times [s].
    degree : int                               Polynomial degree, >= 0, with > degree distinct times.
    """
    d = _stack(dark_frames, "dark_frames", 1)
    t = positive_array(integration_time, "integration_time", "s").reshape(-1)
    if t.size != d.shape[0]:
        raise ValueError(f"integration_time has {t.size} entries for {d.shape[0]} dark frames")
    if not isinstance(degree, int) or degree < 0:
        raise ValueError(f"degree must be an integer >= 0; got {degree!r}")
    if np.unique(t).size <= degree:
        raise ValueError(
            f"a degree-{degree} dark model needs > {degree} distinct integration times; got {describe(np.unique(t))} s"
        )
    ts = float(t.max())
    V = (t[:, None] / ts) ** np.arange(degree + 1)[None, :]
    coef, *_ = np.linalg.lstsq(V, d.reshape(d.shape[0], -1), rcond=None)
    return DarkModel(
        coefficients=np.asarray(coef, np.float64).reshape((degree + 1,) + d.shape[1:]),
        time_scale=ts,
        time_range=(float(t.min()), ts),
    )


#: Colour of each site of a 2×2 Bayer tile, (row parity, column parity) → channel index (R=0, G=1, B=2).
_BAYER_SITES = {"RGGB": {(0, 0): 0, (0, 1): 1, (1, 0): 1, (1, 1): 2}}


def demosaic_bilinear(mosaic: ArrayLike, pattern: str = "RGGB") -> NDArray[np.float64]:
    """Bilinear demosaicing of a Bayer mosaic into R, G, B planes (what a camera's software delivers).

    Each missing value is the mean of the nearest same-colour sites (normalised convolution
    with the kernel [1 2 1; 2 4 2; 1 2 1]/4, edges mirrored); measured sites are kept.  Exact
    for images that are linear in row and column away from the border.

    Parameters
    ----------
    mosaic : array_like (rows, cols)  Raw signal [DN]; site (even row, even col) is the pattern's first letter.
    pattern : str                     Bayer pattern; ``"RGGB"``.

    Returns
    -------
    ndarray (rows, cols, 3)  R, G, B planes [DN].
    """
    from scipy.ndimage import convolve

    if pattern not in _BAYER_SITES:
        raise ValueError(f"Bayer pattern must be one of {sorted(_BAYER_SITES)}; got {pattern!r}")
    m = finite_array(mosaic, "mosaic", "DN")
    if m.ndim != 2 or min(m.shape) < 2:
        raise ValueError(f"mosaic must be a 2-D image of at least 2×2 pixels [DN]; got shape {m.shape}")
    rows, cols = m.shape
    parity_r = (np.arange(rows) % 2)[:, None]
    parity_c = (np.arange(cols) % 2)[None, :]
    kernel = np.array([[1.0, 2.0, 1.0], [2.0, 4.0, 2.0], [1.0, 2.0, 1.0]]) / 4.0
    out = np.empty((rows, cols, 3))
    for ch in range(3):
        mask = np.zeros((rows, cols))
        for (pr, pc), c in _BAYER_SITES[pattern].items():
            if c == ch:
                mask[(parity_r == pr) & (parity_c == pc)] = 1.0
        num = convolve(m * mask, kernel, mode="mirror")
        den = convolve(mask, kernel, mode="mirror")
        out[..., ch] = np.where(mask > 0, m, num / den)
    return out
