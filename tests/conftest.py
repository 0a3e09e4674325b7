"""pytest fixtures; the shared constants and helpers live in :mod:`tests.fixtures`."""
import json
import subprocess
import sys

import pytest

from tests.fixtures import RFSEA, ROOT


@pytest.fixture
def rfsea():
    return RFSEA


@pytest.fixture(scope="session")
def fixed_check():
    """``synth check problems/rfsea_fixed.yaml --json`` through the real CLI, run once per
    session (its 18 exact sampled-data proofs take tens of seconds): (process, document)."""
    r = subprocess.run([sys.executable, "-m", "synth", "check", "problems/rfsea_fixed.yaml",
                        "--json"], cwd=ROOT, capture_output=True, text=True, timeout=900)
    return r, json.loads(r.stdout)
