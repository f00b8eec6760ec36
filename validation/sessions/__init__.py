"""Calibration sessions: the recipes a lab records (:mod:`~pyrosynth.validation.sessions.recipes`), their records
on disk (:mod:`~pyrosynth.validation.sessions.records`) and checkerboard poses that keep the board in view
(:mod:`~pyrosynth.validation.sessions.board_poses`)."""
