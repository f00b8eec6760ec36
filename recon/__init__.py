"""pyrosynth reconstruction: the algorithm under test.

It sees only what a lab would have (images of digital numbers, calibration-session
images, blackbody set-points, integration times, nominal camera data, a plate's
rotation-stage angle, a known ε(λ, θ) table).  It never imports ``scenes`` or the
renderer and never reads ground truth; ``tests/test_architecture.py`` enforces
this.  It may use the shared physics laws of :mod:`pyrosynth.sim.physics`
(constants, radiometry, Fresnel) and nothing else of ``sim``.

Modules
-------
``camera_data``            nominal channels and cameras, effective wavelengths
``lab_data``               frames and blackbody calibration series
``radiometric_calibration`` light-field eq. 18 cubic fit, physically based band-response fit
``nir_calibration``        stereo-NIR eqs. 9–14: polynomial, power, extended wavelength (deg. 2, 3)
``calibration_comparison`` the stereo-NIR paper's Tables 1–2 statistics
``ratio``                  two-colour temperature: Wien form, exact band ratio, grey-body bias
``true_temperature``       ε(λ, θ) tables, eq. 3 (Wien) and the exact band form
``preprocessing``          dead pixels, proximity restoration, striping (dark) model
``frame_cleanup``          one camera's defective pixels and dark model, applied to every frame
``stereo_calibration``     checkerboard corners, stereo calibration (Zhang 2000), ``stereo.yml``
``stereo_matching``        speckle masks, dense (SGBM + refinement) and sparse (SIFT + epipolar) matching
``surface``                triangulation, PCA normals, observation angles
``surface_map``            the per-pixel surface and its files ``surface.npz``, ``surface.ply``
``stereo_pipeline``        the stereo-NIR 3D thermometry pipeline, its steps in registries
``methods``                per-pixel methods with one calling convention
``registry``               methods and calibration models by name
``tomography``             flame tomography: recon grid, ray–voxel system matrix (Siddon), plenoptic rows
``tomography_solvers``     LSQR, damped LSQR, non-negative LS, total variation, by name
``tomography_temperature`` voxel temperatures: two-colour ratio, one band and a known κ (eq. 24)
"""
