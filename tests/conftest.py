"""pytest fixtures; the shared constants and helpers live in :mod:`tests.fixtures`."""
import pytest

from tests.fixtures import RFSEA


@pytest.fixture
def rfsea():
    return RFSEA
