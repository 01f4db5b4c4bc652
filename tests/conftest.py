"""Shared fixtures. The default suite is self-contained; real captures are optional."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
REAL_DATA = REPO.parent / "shared" / "data" / "real"


@pytest.fixture
def real_data() -> Path:
    """``../shared/data/real`` when present; the test is skipped otherwise."""
    if not REAL_DATA.is_dir():
        pytest.skip("real captures (../shared/data/real) not available")
    return REAL_DATA
