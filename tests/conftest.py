import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from synth.model.core import Design, Gains, Plant, Structure  # noqa: E402

# The RFSEA of the paper's Table sys_params, in spring coordinates (docs/model.md).
RFSEA = Plant(J_m=6.4e-6, B_m=6.0e-5, J_l=7.0, B_l=100.0, K=141350.0, N=1.2732366e-4)
# The same with a 20 % / -30 % nominal-model mismatch (the DOB inverts Jh_m, Bh_m).
RFSEA_MISMATCH = Plant(J_m=6.4e-6, B_m=6.0e-5, J_l=7.0, B_l=100.0, K=141350.0, N=1.2732366e-4,
                       Jh_m=6.4e-6 * 1.2, Bh_m=6.0e-5 * 0.7)

STRUCTURES = [("none", "zero"), ("none", "proposed"), ("dobm", "zero"), ("dobm", "proposed"),
              ("dobt", "zero"), ("dobt", "original"), ("dobt", "proposed")]


def make_design(arch, ff, plant=RFSEA, convention="normalized", **gains):
    g = dict(K_p=1.0, K_d=0.05, f_dob_hz=50.0, K_imp=0.5 * plant.K, B_imp=0.0, q_damping=1.0)
    g.update(gains)
    return Design(plant, Structure(arch, ff, convention), Gains(**g))


@pytest.fixture
def rfsea():
    return RFSEA
