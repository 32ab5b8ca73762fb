"""Messages for the GUI tests, built from the wire examples."""

from __future__ import annotations

import pytest

from schemas.examples import examples


@pytest.fixture
def messages():
    return examples()
