"""Jobs that run the forward model: rendering a scene or series to a folder (:mod:`~pyrosynth.validation.jobs.render`)
and the executor that runs many jobs serially or on Dask (:mod:`~pyrosynth.validation.jobs.executor`)."""
