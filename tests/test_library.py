"""slewbench library v1 (cases/library): frozen files, verified table, certified optima.

The generator must reproduce every value of the committed case files (no solve; strings and
integers exactly, floats to benchmark.cases.library.CHECK_RTOL, since their last digits depend on the
numpy/scipy build); the table must hold what the files hash to; the analytic cases' J* must
equal the closed form 12 I^2 Phi^2 / T^3 (source: analytic, docs/analytic-optima.md), computed
here from the case files alone; a seeded handful of the other cases is solved again and must
give the table's J* to 1e-8.
"""

from __future__ import annotations

import csv
import hashlib
import json
import random
from pathlib import Path

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

import numpy as np
import pytest

from benchmark.cases.casefile import load_case
from benchmark.cases.library import (CATEGORIES, LIBRARY_DIR, REFERENCE_COLUMNS, case_files,
                               check_library, load_library, optimum_winding, reference_options)
from solvers.core.attitude import quat_conjugate, quat_from_rotvec, quat_multiply, rotvec_from_quat
from solvers.core.case import Case

ROOT = Path(__file__).resolve().parent.parent


def _table():
    with open(LIBRARY_DIR / "reference.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _json_rows():
    return {r["name"]: r for r in json.loads((LIBRARY_DIR / "reference.json").read_text())["cases"]}


def test_generator_reproduces_the_committed_case_files():
    """Every value of every committed case file, not its bytes: the last digit of a float
    (``qT = [0.5693200982952168, ...]`` written, ``...167`` regenerated) depends on the
    rounding of the numpy/scipy build, and the committed files, whose hashes the table and
    the leaderboard record, are never rewritten to follow a build. The files' bytes must still
    be what the table records."""
    generated = case_files()
    on_disk = {p.name for p in LIBRARY_DIR.glob("*.toml")}
    assert set(generated) == on_disk
    table = {r["name"]: r for r in _table()}
    assert {f"{name}.toml" for name in table} == on_disk
    moved = check_library()
    assert not moved, "\n".join(str(c) for changes in moved.values() for c in changes)
    for name in generated:
        committed = (LIBRARY_DIR / name).read_bytes()
        assert hashlib.sha256(committed).hexdigest() == table[name[:-5]]["file_sha256"]


def _copy_case_files(tmp_path):
    for path in LIBRARY_DIR.glob("*.toml"):
        (tmp_path / path.name).write_bytes(path.read_bytes())
    return tmp_path


def _ulps(x, n):
    """``x`` moved by ``n`` ulps."""
    for _ in range(abs(n)):
        x = float(np.nextafter(x, np.inf if n > 0 else -np.inf))
    return x


def test_check_passes_last_digit_changes(tmp_path, capsys):
    """A build that rounds differently: the last digits of qT, w0 and the bias of committed
    files moved by a few ulps (of the field's largest component) must not count as a change."""
    from benchmark.cases.library import main

    lib = _copy_case_files(tmp_path)
    victim = lib / "lib-momentum-bias-08.toml"
    doc = tomllib.loads(victim.read_text())
    text = victim.read_text()
    for field, n in (("qT", 3), ("w0", -2), ("momentum_bias", 4)):
        section = "slew" if field != "momentum_bias" else "body"
        old = doc[section][field]
        new = [_ulps(v, n) for v in old]
        assert new != old
        written = f"{field} = [{', '.join(repr(v) for v in old)}]"
        assert text.count(written) == 1
        text = text.replace(written, f"{field} = [{', '.join(repr(v) for v in new)}]")
    victim.write_text(text)
    assert check_library(lib) == {}
    capsys.readouterr()
    assert main(["check", "--dir", str(lib)]) == 0
    out = capsys.readouterr()
    assert "64 of 64 case files reproduced" in out.out and out.err == ""


def test_check_reports_a_value_moved_beyond_the_tolerance(tmp_path, capsys):
    """A planted change of 1e-9 relative in one quaternion component (far beyond the
    tolerance, far below anything a print would show) is reported with its file and field,
    one line, and the command fails."""
    from benchmark.cases.library import CHECK_RTOL, main

    assert CHECK_RTOL <= 1e-11  # the planted change below is beyond it
    lib = _copy_case_files(tmp_path)
    victim = lib / "lib-rest-to-rest-03.toml"
    committed = tomllib.loads(victim.read_text())["slew"]["qT"][2]
    planted = committed * (1.0 + 1e-9)
    assert victim.read_text().count(repr(committed)) == 1
    victim.write_text(victim.read_text().replace(repr(committed), repr(planted)))
    moved = check_library(lib)
    assert list(moved) == ["lib-rest-to-rest-03.toml"]
    (change,) = moved["lib-rest-to-rest-03.toml"]
    assert (change.field, change.committed) == ("slew.qT[2]", planted)
    assert change.regenerated == pytest.approx(committed, rel=1e-15, abs=0)
    capsys.readouterr()
    assert main(["check", "--dir", str(lib)]) == 1
    out = capsys.readouterr()
    assert "63 of 64 case files reproduced" in out.out
    assert out.err == (f"differs: lib-rest-to-rest-03.toml: slew.qT[2]: committed "
                       f"{planted!r}, regenerated {change.regenerated!r}\n")


def test_compare_case_files_field_by_field():
    """Strings, integers and types exactly; floats against their field's magnitude; a key on
    one side only is reported; exact zeros stay exact."""
    from benchmark.cases.library import MISSING, compare_case_files

    base = {"name": "a", "body": {"inertia": [1000.0, 2000.0, 3000.0], "momentum_bias":
                                  [0.0, 0.0, 0.0]},
            "slew": {"duration": 20.0, "q0": [1e-3, 0.0, 0.0, 0.9999995]}}

    def changed(**edits):
        doc = json.loads(json.dumps(base))
        for path, value in edits.items():
            section, key = path.split("__")
            doc[section][key] = value
        return [(c.field, c.committed, c.regenerated) for c in compare_case_files(base, doc)]

    assert compare_case_files(base, json.loads(json.dumps(base))) == []
    # a small component moved by an ulp of the field (1.0), 1e-13 of itself: unchanged
    assert changed(slew__q0=[1e-3 + 1e-16, 0.0, 0.0, 0.9999995]) == []
    assert changed(slew__q0=[1e-3, 1e-16, 0.0, 0.9999995]) == []
    assert changed(slew__q0=[1e-3 * (1 + 1e-6), 0.0, 0.0, 0.9999995]) == [
        ("slew.q0[0]", 1e-3, 1e-3 * (1 + 1e-6))]
    # an all-zero field is held to exact zeros (the sign of zero is not a value)
    assert changed(body__momentum_bias=[0.0, 1e-300, 0.0]) == [
        ("body.momentum_bias[1]", 0.0, 1e-300)]
    assert changed(body__momentum_bias=[-0.0, 0.0, 0.0]) == []
    # scalars against themselves; integers and types exactly
    assert changed(slew__duration=20.0 * (1 + 1e-13)) == []
    assert changed(slew__duration=20.0 * (1 + 1e-11)) == [
        ("slew.duration", 20.0, 20.0 * (1 + 1e-11))]
    assert changed(slew__duration=20) == [("slew.duration", 20.0, 20)]
    assert changed(body__inertia=[1000.0, 2000.0]) == [
        ("body.inertia", [1000.0, 2000.0, 3000.0], [1000.0, 2000.0])]
    doc = json.loads(json.dumps(base))
    doc["name"] = "b"
    doc["slew"]["wT"] = [0.0, 0.0, 0.0]
    del doc["body"]["momentum_bias"]
    assert [(c.field, c.committed, c.regenerated) for c in compare_case_files(base, doc)] == [
        ("name", "a", "b"), ("body.momentum_bias", [0.0, 0.0, 0.0], MISSING),
        ("slew.wT", MISSING, [0.0, 0.0, 0.0])]


def test_the_library_covers_what_it_promises():
    entries = load_library()  # verifies every case hash against the table
    assert len(entries) >= 60
    rows = [e.row for e in entries]
    assert {r["category"] for r in rows} == set(CATEGORIES)
    assert {r["body"] for r in rows} == {"spherical", "axisymmetric", "asymmetric", "near-flat"}
    assert {r["target"] for r in rows} == {"rest", "moving"}
    assert any(r["momentum_bias_Nms"] > 0 for r in rows)
    assert any(r["momentum_bias_Nms"] == 0 for r in rows)
    assert max(r["slew_angle_deg"] for r in rows) == pytest.approx(180.0, abs=1e-9)
    assert min(r["duration_s"] for r in rows) <= 30.0  # agile
    assert all(r["status"] == "certified" for r in rows)
    for e in entries:
        moments = np.sort(np.linalg.eigvalsh(e.case.inertia))
        if e.row["body"] == "near-flat":  # within 1.1% of the limit I3 = I1 + I2
            assert moments[2] >= 0.989 * (moments[0] + moments[1])
        assert e.case.description.startswith(f"[{e.category}]")
    assert list(_table()[0]) == list(REFERENCE_COLUMNS)


def test_analytic_cases_equal_the_closed_form_from_the_case_files():
    """Source: analytic. The slew axis u is the principal axis of q0^-1 qT; it must be a
    principal axis of the body (I u parallel to u), the case rest to rest without bias."""
    rows = [r for r in _table() if r["analytic"] == "true"]
    assert len(rows) >= 16
    for row in rows:
        case = load_case(LIBRARY_DIR / f"{row['name']}.toml")
        assert not np.any(case.w0) and not np.any(case.wT) and not np.any(case.momentum_bias)
        phi = rotvec_from_quat(quat_multiply(quat_conjugate(case.q0), case.qT))
        angle = float(np.linalg.norm(phi))
        u = phi / angle
        Iu = case.inertia @ u
        assert np.linalg.norm(np.cross(Iu, u)) <= 1e-9 * np.linalg.norm(Iu), row["name"]
        moment = float(u @ Iu)
        closed_form = 12.0 * moment**2 * angle**2 / case.duration**3
        assert float(row["J_star"]) == pytest.approx(closed_form, rel=1e-9), row["name"]
        assert float(row["eigen_axis_J"]) == pytest.approx(closed_form, rel=1e-12)


def test_major_axis_slews_of_near_flat_bodies_beat_the_eigen_axis_cubic():
    """The eigen-axis cubic is an extremal but not the optimum there (its cost is an upper
    bound): the certified J* must be below it."""
    rows = [r for r in _table() if r["category"] == "near-flat" and r["eigen_axis_J"]]
    assert rows
    for row in rows:
        assert float(row["J_star"]) < 0.99 * float(row["eigen_axis_J"])


@pytest.mark.parametrize("winding", [-2, -1, 0, 1, 2])
@pytest.mark.parametrize("angle_deg", [40.0, 179.0])
def test_winding_of_an_eigen_axis_path(winding, angle_deg):
    """A path turning theta + 2 pi m about the principal axis has winding m and ends on the
    sign (-1)^m of the principal target (built here from quaternion exponentials only)."""
    q0 = np.array([0.1, -0.5, 0.3, 0.8]) / np.linalg.norm([0.1, -0.5, 0.3, 0.8])
    u = np.array([2.0, -1.0, 2.0]) / 3.0
    theta = np.radians(angle_deg)
    qT = quat_multiply(q0, quat_from_rotvec(theta * u))
    s = np.linspace(0.0, 1.0, 2001)
    q = quat_multiply(q0, quat_from_rotvec(np.outer(s * (theta + 2 * np.pi * winding), u)))
    case = Case.build("w", [1.0, 1.0, 1.0], 10.0, 1.0, q0, np.zeros(3), qT, wT=np.zeros(3))
    m, sign = optimum_winding(case, {"q": q})
    assert m == winding
    assert sign == (-1) ** (winding % 2)
    assert np.allclose(q[-1], sign * case.qT, atol=1e-12)


def test_every_row_sign_agrees_with_its_winding():
    for row in _table():
        case = load_case(LIBRARY_DIR / f"{row['name']}.toml")
        rel = quat_multiply(quat_conjugate(case.q0), case.qT)
        base = 1 if rel[3] >= 0 else -1
        assert int(row["sign"]) == base * (-1) ** (int(row["winding"]) % 2), row["name"]
        assert int(row["n_local_optima"]) >= 1


def _tie(row_json):
    local = sorted(o["J"] for o in row_json["local_optima"])
    return len(local) > 1 and local[1] - local[0] <= 1e-6 * abs(local[0])


def _check_resolved(name):
    from solvers.optimal_control.optimum import solve_optimum

    row = {r["name"]: r for r in _table()}[name]
    case = load_case(LIBRARY_DIR / f"{name}.toml")
    result = solve_optimum(case, reference_options())
    assert result.status == "certified", result.message
    assert result.J == pytest.approx(float(row["J_star"]), rel=1e-8)
    if not _tie(_json_rows()[name]):
        winding, sign = optimum_winding(case, result.trajectory)
        assert (sign, winding) == (int(row["sign"]), int(row["winding"]))
        assert result.sign == sign


# a seeded handful of the non-analytic cases (random.Random(2026).sample(rows, 2))
_HANDFUL = random.Random(2026).sample([r["name"] for r in _table() if r["analytic"] == "false"],
                                      2)


@pytest.mark.parametrize("name", _HANDFUL)
def test_a_seeded_handful_resolves_to_the_table(name):
    _check_resolved(name)


@pytest.mark.slow
@pytest.mark.parametrize("name", [r["name"] for r in _table()])
def test_every_case_resolves_to_the_table(name):
    _check_resolved(name)


def test_check_command_reports_a_changed_case_file(tmp_path, capsys):
    from benchmark.cases.library import main

    assert main(["check"]) == 0
    assert "64 of 64 case files reproduced" in capsys.readouterr().out
    victim = _copy_case_files(tmp_path) / "lib-agile-01.toml"
    victim.write_text(victim.read_text().replace("duration = 20.0", "duration = 20.5"))
    assert main(["check", "--dir", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err == ("differs: lib-agile-01.toml: slew.duration: committed 20.5, regenerated "
                   "20.0\n")
    victim.unlink()
    assert main(["check", "--dir", str(tmp_path)]) == 1
    assert capsys.readouterr().err.startswith("differs: lib-agile-01.toml: committed (missing)")


def test_docs_cite_the_committed_table():
    """docs/library.md's citation ("How to cite it") names the committed table's hash."""
    digest = hashlib.sha256((LIBRARY_DIR / "reference.csv").read_bytes()).hexdigest()
    assert f"sha256 {digest}" in (ROOT / "docs" / "library.md").read_text()
