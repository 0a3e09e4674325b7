"""pytest fixtures; the shared constants and helpers live in :mod:`tests.fixtures`."""
import json
import os
import subprocess
import sys

import pytest

from tests.fixtures import RFSEA, ROOT

# the suite's CLI runs synthesise structure by structure: pytest-xdist already keeps every
# core busy (the parallel path has its own tests: test_synthesis.py, test_cli.py)
os.environ.setdefault("SYNTH_JOBS", "1")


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
