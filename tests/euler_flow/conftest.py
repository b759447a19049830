"""Shared fixtures of the Euler tests: a private cache folder so tests never read stale entries,
and the 16x6 flow model (one per test module) on the free-stream far field: the tests that use it
quote figures measured on it (the wake far field, the default, has tests of its own)."""
import pytest

from aero_struct import SectionParams
from euler_flow import EulerFlow


@pytest.fixture(autouse=True, scope="session")
def _private_cache(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setenv("AEROHARVEST_CACHE", str(tmp_path_factory.mktemp("euler_cache")))
    yield
    mp.undo()


@pytest.fixture(scope="module")
def flow16():
    return EulerFlow(SectionParams(), mach=0.10, mesh="16x6", far_field="freestream")
