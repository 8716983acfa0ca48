"""Shared fixtures: paths to the CRDLD images copied into test/fixtures (never ../shared)."""

from pathlib import Path

import pytest

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"


@pytest.fixture(scope="session")
def crdld_dir() -> Path:
    return FIXTURES / "crdld"


@pytest.fixture(scope="session")
def maize_dir() -> Path:
    return FIXTURES / "maize"
