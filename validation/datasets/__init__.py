"""Datasets: the spec (:mod:`~pyrosynth.validation.datasets.spec`), its calibration sessions
(:mod:`~pyrosynth.validation.datasets.sessions`), the writer and verifier (:mod:`~pyrosynth.validation.datasets.writer`),
the runner (:mod:`~pyrosynth.validation.datasets.runner`) and the reader (:mod:`~pyrosynth.validation.datasets.reader`)."""
