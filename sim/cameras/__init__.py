"""Camera models: the ideal pinhole, OpenCV intrinsics with lens distortion, stereo rigs, and the scene-file
tables that make them (:mod:`~pyrosynth.sim.cameras.factory`). Imports :mod:`pyrosynth.sim.physics`, the sensor and
the truth writers; Mitsuba only inside methods that build a sensor dictionary.
"""
