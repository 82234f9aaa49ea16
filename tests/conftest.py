import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

PAPER_CASE_NAMES = ("paper-1", "paper-2", "paper-3")


def load_paper_cases():
    """The paper's three examples, from their one definition: ``cases/paper-{1,2,3}.toml``."""
    from benchmark.casefile import load_case

    return {name: load_case(ROOT / "cases" / f"{name}.toml") for name in PAPER_CASE_NAMES}


@pytest.fixture(scope="session")
def paper_cases():
    """The paper's three examples (Tanygin, Examples), read from ``cases/*.toml``."""
    return load_paper_cases()
