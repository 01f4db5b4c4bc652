from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from mosquitto_broker import MosquittoBroker


@pytest.fixture
def broker(tmp_path: Path) -> Iterator[MosquittoBroker]:
    """A running anonymous mosquitto on a free loopback port."""
    (tmp_path / "broker").mkdir()
    b = MosquittoBroker(tmp_path / "broker").start()
    yield b
    b.stop()
