"""The Mitsuba 3 adapter: variant set-up and plugin registration (:mod:`~pyrosynth.sim.mitsuba.variant`), scene
files to Mitsuba dictionaries (:mod:`~pyrosynth.sim.mitsuba.scene`), the render loop
(:mod:`~pyrosynth.sim.mitsuba.render`), Dr.Jit twins of the physics laws and the plugins (``plugins/``).

Nothing here imports Mitsuba at import time; :func:`~pyrosynth.sim.mitsuba.variant.use_variant` does.
"""
