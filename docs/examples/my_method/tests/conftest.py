"""The dataset the regression tests read: ``MY_METHOD_DATASET`` if set (a folder written by
``pyrosynth dataset data/dataset.toml --out DIR``), else rendered once per test session (~25 s on 2 cores)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    given = os.environ.get("MY_METHOD_DATASET")
    if given:
        return Path(given)
    from pyrosynth.validation.datasets.runner import run_dataset

    out = tmp_path_factory.mktemp("data") / "grey_plates"
    run_dataset(HERE / "data" / "dataset.toml", out, workers=0, progress=False, say=lambda m: None)
    return out
