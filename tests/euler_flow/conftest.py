"""Shared fixtures of the Euler tests: a private cache folder so tests never read stale entries."""
import pytest


@pytest.fixture(autouse=True, scope="session")
def _private_cache(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setenv("AEROHARVEST_CACHE", str(tmp_path_factory.mktemp("euler_cache")))
    yield
    mp.undo()
