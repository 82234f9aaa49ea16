"""Every paper equation that slewbench implements is tagged at the line that implements it.

``grep -rn "Eq 57" solvers`` must lead a reader of the paper to the code. A tag is a comment
naming the equation, ``# Eq 57`` or ``# Eqs 41, 43`` (it may follow code on the same line).
Equation numbers are the paper's (Tanygin, closed-loop near-optimal slew control with
interpolation polynomials).
"""

import re
from pathlib import Path

import pytest

SOLVERS = Path(__file__).resolve().parents[1] / "solvers"

# What solvers/ implements: the rotation-vector kinematics (2-4), the osculating law (1), the
# 4-point basis in both forms (11-22, 37-48), the Lagrange law (56-59), the cost and the
# dynamics (52, 53), the sensitivities (60-62) and the kinematic measure (64).
IMPLEMENTED = [1, 2, 3, 4, *range(11, 23), *range(37, 49), 52, 53, 56, 57, 58, 59, 60, 61,
               62, 64]

_EQ = re.compile(r"\bEqs?\s+((?:\d+(?:\s*(?:,|-|and)\s*)?)+)")


def equations_named(comment):
    """The equation numbers a comment names: ``Eq 3``, ``Eqs 41, 43``, ``Eqs 60-62``."""
    numbers = set()
    for match in _EQ.finditer(comment):
        for part in re.split(r"\s*(?:,|and)\s*", match.group(1).strip()):
            if "-" in part:
                lo, hi = (int(x) for x in part.split("-") if x)
                numbers.update(range(lo, hi + 1))
            elif part:
                numbers.add(int(part))
    return numbers


def _tagged_equations():
    found = {}
    for path in sorted(SOLVERS.rglob("*.py")):
        for lineno, line in enumerate(path.read_text().splitlines(), 1):
            if "#" not in line:
                continue
            for n in equations_named(line.split("#", 1)[1]):
                found.setdefault(n, []).append(f"{path.relative_to(SOLVERS)}:{lineno}")
    return found


TAGGED = _tagged_equations()


@pytest.mark.parametrize("equation", IMPLEMENTED)
def test_equation_is_tagged_where_it_is_implemented(equation):
    assert equation in TAGGED, f"no '# Eq {equation}' comment in solvers/"


def test_tag_parser_reads_lists_and_ranges():
    assert equations_named(" Eqs 41, 43 and 45; see Eq 60-62") == {41, 43, 45, 60, 61, 62}
    assert equations_named(" Eq 52 (J_M), Eq 64 (Jr)") == {52, 64}
    assert equations_named(" the equation of motion") == set()
