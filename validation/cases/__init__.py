"""Validation case runners (see :mod:`pyrosynth.validation.suite`): each renders, reconstructs and scores one experiment."""
