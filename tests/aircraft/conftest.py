"""The aircraft tests see only the models they set up: a user's own search path
(SSM_AIRCRAFT_PATH, aircraft/folders.py) would add models to every listing."""

import pytest


@pytest.fixture(autouse=True)
def _no_user_search_path(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("SSM_AIRCRAFT_PATH", raising=False)
