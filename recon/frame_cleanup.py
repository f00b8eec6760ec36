"""Frame clean-up of one camera before anything else (stereo-NIR paper §4.1), as one object.

:class:`FrameCleanup` joins the two models of :mod:`pyrosynth.recon.preprocessing`: the
defective-pixel mask (dead and stuck pixels, the low cluster of temporal variance over an
intensity series) and the per-pixel dark model (striping and dark signal as polynomials of the
integration time, from a dark series).  Every raw frame is cleaned the same way:

    restored(raw) − restored(dark(t))  =  restored(raw − dark(t))

(proximity restoration is linear, so restoring the raw frame and the dark frame separately gives
the net frame with the defects restored, and keeps the raw level for saturation checks).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pyrosynth.recon._checks import finite_array, positive_array, positive_scalar
from pyrosynth.recon.lab_data import Frame
from pyrosynth.recon.preprocessing import DarkModel, dead_pixel_mask, fit_dark_model, restore_pixels

__all__ = ["FrameCleanup", "fit_frame_cleanup"]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class FrameCleanup:
    """Defective pixels and dark model of one camera.

    Parameters
    ----------
    defective : ndarray of bool (rows, cols)  Dead or stuck pixels (restored from their neighbours).
    dark : DarkModel                          Dark signal per pixel against integration time [DN].
    """

    defective: NDArray[np.bool_]
    dark: DarkModel

    def __post_init__(self) -> None:
        m = np.array(self.defective)
        if m.dtype != bool or m.ndim != 2:
            raise TypeError(f"defective must be a 2-D boolean mask; got dtype {m.dtype}, shape {m.shape}")
        if not isinstance(self.dark, DarkModel):
            raise TypeError(f"dark must be a pyrosynth.recon.preprocessing.DarkModel; got {type(self.dark).__name__}")
        if self.dark.coefficients.shape[1:] != m.shape:
            raise ValueError(
                f"dark model of shape {self.dark.coefficients.shape[1:]} does not match the mask {m.shape}"
            )
        m.flags.writeable = False
        object.__setattr__(self, "defective", m)

    @property
    def shape(self) -> tuple[int, int]:
        """Image shape (rows, cols) [px]."""
        return self.defective.shape

    def restore(self, image: ArrayLike) -> NDArray[np.float64]:
        """``image`` (rows, cols) or (..., rows, cols) with the defective pixels restored [same unit]."""
        img = finite_array(image, "image", "DN")
        if img.shape[-2:] != self.shape:
            raise ValueError(f"image of shape {img.shape} does not match the camera's {self.shape} (rows, cols last)")
        return restore_pixels(img, self.defective) if self.defective.any() else img.astype(float)

    def net(self, raw: ArrayLike, integration_time: float) -> NDArray[np.float64]:
        """Cleaned net signal restored(raw − dark(t)) [DN], shape (rows, cols).

        Parameters
        ----------
        raw : array_like (rows, cols)  Raw frame, or a mean of frames at one integration time [DN].
        integration_time : float       t [s].
        """
        t = positive_scalar(integration_time, "integration_time", "s")
        r = finite_array(raw, "raw", "DN")
        if r.shape != self.shape:
            raise ValueError(f"raw frame of shape {r.shape} does not match the camera's {self.shape} (rows, cols)")
        return self.restore(r - self.dark.dark_frame(t))

    def frame(
        self, raw: ArrayLike, integration_time: float, *, channel: str = "NIR", saturation_dn: float | None = None
    ) -> Frame:
        """A :class:`pyrosynth.recon.lab_data.Frame` of the restored raw signal and the restored dark at t."""
        t = positive_scalar(integration_time, "integration_time", "s")
        return Frame(
            signals={channel: self.restore(raw)},
            integration_time=t,
            dark={channel: self.restore(self.dark.dark_frame(t))},
            saturation_dn=saturation_dn,
        )


def fit_frame_cleanup(
    intensity_frames: ArrayLike,
    dark_frames: ArrayLike,
    dark_times: ArrayLike,
    *,
    dark_degree: int = 2,
    min_separation: float = 100.0,
) -> FrameCleanup:
    """Defective pixels from an intensity series and the dark model from a dark series.

    Parameters
    ----------
    intensity_frames : array_like (n, rows, cols)  >= 3 raw frames of scenes of varying intensity [DN].
    dark_frames : array_like (m, rows, cols)       Raw dark frames (lens cap on) [DN].
    dark_times : array_like (m,)                   Their integration times [s] (> ``dark_degree`` distinct ones).
    dark_degree : int                              Degree of the dark polynomial in t [-].
    min_separation : float                         Variance-cluster separation (:func:`pyrosynth.recon.preprocessing.dead_pixel_mask`) [-].
    """
    positive_array(dark_times, "dark_times", "s")
    mask = dead_pixel_mask(intensity_frames, min_separation=min_separation)
    dark = fit_dark_model(dark_frames, dark_times, degree=dark_degree)
    return FrameCleanup(defective=mask, dark=dark)
