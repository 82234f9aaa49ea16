import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from solvers.core.case import Case  # noqa: E402

PAPER_Q0 = [0.0, 0.0, 1.0, 0.0]
PAPER_QT = [-0.3829, -0.6621, 0.4139, 0.4936]


@pytest.fixture(scope="session")
def paper_cases():
    """The paper's three examples (Tanygin, Examples), spherical moment 1000 kg m^2."""
    c1 = Case.build("paper-1", [1000.0] * 3, 180.0, 1.0, PAPER_Q0, np.radians([0, 0, 0.055]),
                    PAPER_QT, qT_next=[-0.3840, -0.6675, 0.4101, 0.4886])
    agile = dict(duration=180.0, sample_period=1.0, q0=PAPER_Q0,
                 w0=np.radians([5.55, 0, 0.055]), qT=PAPER_QT,
                 qT_next=[-0.3923, -0.7095, 0.3784, 0.4468])
    c2 = Case.build("paper-2", [1000.0] * 3, **agile)
    c3 = Case.build("paper-3", [4500.0, 2500.0, 1500.0], **agile)
    return {"paper-1": c1, "paper-2": c2, "paper-3": c3}
