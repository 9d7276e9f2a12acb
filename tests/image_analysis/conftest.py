"""Shared fixtures of the image-analysis tests: the real-image datasets shipped in
``datasets/images/`` (:func:`datasets.reference.image_dataset`), the acceptance
thresholds (``acceptance.toml``) and the float-comparison helper."""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from datasets.reference import image_dataset

ACCEPTANCE = tomllib.loads((Path(__file__).parent / "acceptance.toml").read_text())


def assert_close(actual, expected, atol: float, what: str) -> None:
    """The one float comparison of these tests: ``|actual - expected| <= atol``
    everywhere (nan never passes), with a message that says what was compared."""
    a = np.asarray(actual, float)
    e = np.asarray(expected, float)
    err = np.abs(a - e)
    assert np.all(np.isfinite(err)), f"{what}: non-finite values in {a!r}"
    assert np.all(err <= atol), f"{what}: max error {err.max():.4g} > tolerance {atol:.4g}"


@pytest.fixture(scope="session")
def acceptance() -> dict:
    return ACCEPTANCE


@pytest.fixture(scope="session")
def image_data() -> Callable[[str], Path]:
    """``image_data(name)``: the folder of a shipped real-image dataset; the test fails
    (never skips) if it is missing, since the data is part of the project."""

    def folder(name: str) -> Path:
        try:
            return image_dataset(name)
        except FileNotFoundError as missing:
            message = str(missing)
        pytest.fail(message, pytrace=False)

    return folder


@pytest.fixture(scope="session")
def close():
    return assert_close
