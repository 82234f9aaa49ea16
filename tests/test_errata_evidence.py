"""Evidence for three errata that earlier rested on the reproduction's own claims.

* **Eq 63** (a derived error): the exact rate-error dynamics under the feed-forward of Eq 59,
  derived with sympy from Euler's equation alone, carry the quadratic term ``e x I e`` that the
  printed equation omits; on paper case 3 the printed form leaves a residual the exact form
  does not, with ``e'`` taken by finite differences of the simulated history (not from the
  simulator's right-hand side).
* **Example 3's body** (a derived error): the published principal moments violate the
  triangle inequality by arithmetic, and the committed case file is the published body.
* **The Examples text** (a reading): "the guidance law passes through the attitude at T + dt"
  fails for every case: the body's own torque-free coast from its state at T, integrated here
  with scipy, misses qT_next, and the miss is the rate error at T carried over one period.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from solvers.simulators.batch import simulate_batch
from solvers.simulators.loop import SimulationOptions


def _sym_vector(name):
    return sp.Matrix(sp.symbols(f"{name}1:4"))


def test_eq63_exact_error_dynamics_by_sympy():
    """With M = I w^' + w^ x (I w^ + h) (Eq 59) and I w' + w x (I w + h) = M (Eq 53), the
    error e = w^ - w obeys I e' + e x I w + w x I e + e x I e + e x h = 0 identically."""
    I = sp.Matrix(3, 3, lambda i, j: sp.Symbol(f"I{min(i, j)}{max(i, j)}"))  # symmetric
    w, e, h, w_hat_dot = (_sym_vector(n) for n in ("w", "e", "h", "a"))
    w_hat = w + e
    torque = I * w_hat_dot + w_hat.cross(I * w_hat + h)
    w_dot = I.inv() * (torque - w.cross(I * w + h))
    e_dot = w_hat_dot - w_dot
    exact = I * e_dot + e.cross(I * w) + w.cross(I * e) + e.cross(I * e) + e.cross(h)
    assert sp.simplify(exact) == sp.zeros(3, 1)
    printed = exact - e.cross(I * e)
    assert sp.simplify(printed) != sp.zeros(3, 1)  # the omitted term is not zero in general


def test_eq63_as_printed_leaves_a_residual_on_paper_case_3(paper_cases):
    case = paper_cases["paper-3"]
    sim = simulate_batch([case], "lagrange", SimulationOptions(samples_per_interval=50),
                         histories=True)[0]
    assert sim.status == "ok"
    h = sim.history
    t, w, w_hat = h["t"], h["w"], h["w_des"]
    dt = case.sample_period
    e = w_hat - w
    # central differences inside each sample period only: w^ jumps at the updates, and the
    # history's point at an update time holds the value of the period that ends there
    local = t / dt - np.floor(t / dt + 1e-9)
    step = np.diff(t)
    margin = 1.5 * np.median(step) / dt
    inner = np.flatnonzero((local[1:-1] > margin) & (local[1:-1] < 1 - margin)
                           & (t[1:-1] < case.duration - dt))
    i = inner + 1
    e_dot = (e[i + 1] - e[i - 1]) / (step[i] + step[i - 1])[:, None]
    I, bias = case.inertia, case.momentum_bias
    Ie, Iw = e[i] @ I.T, w[i] @ I.T
    printed = e_dot @ I.T + np.cross(e[i], Iw) + np.cross(w[i], Ie) + np.cross(e[i], bias)
    exact = printed + np.cross(e[i], Ie)
    scale = np.max(np.linalg.norm(e_dot @ I.T, axis=1))
    printed_rel = np.max(np.linalg.norm(printed, axis=1)) / scale
    exact_rel = np.max(np.linalg.norm(exact, axis=1)) / scale
    assert printed_rel > 1e-3  # the omitted e x I e shows: 4.2e-3 at 50 samples per period
    assert exact_rel < 1e-2 * printed_rel  # the exact form: 1e-6, the differencing error


def test_example_3_body_violates_the_triangle_inequality(tmp_path):
    from benchmark.cases.casefile import load_case
    from pathlib import Path

    published = np.diag([4500.0, 2500.0, 1500.0])  # Tanygin, Examples, case 3
    moments = np.sort(np.linalg.eigvalsh(published))[::-1]
    assert moments[0] > moments[1] + moments[2]  # 4500 > 4000: no rigid body
    source = Path(__file__).resolve().parent.parent / "cases" / "paper-3.toml"
    case = load_case(source)
    assert np.array_equal(case.inertia, published)
    stripped = tmp_path / "paper-3.toml"
    stripped.write_text(source.read_text().replace("allow_unphysical_inertia = true\n", ""))
    with pytest.raises(Exception, match=r"triangle inequality \(4500 > 2500 \+ 1500\)"):
        load_case(stripped)


def _coast(q, w, inertia, bias, duration):
    """Torque-free coast by scipy: rotation matrix (body to inertial) and body rate."""
    inv = np.linalg.inv(inertia)

    def rhs(_, y):
        R, om = y[:9].reshape(3, 3), y[9:]
        skew = np.array([[0, -om[2], om[1]], [om[2], 0, -om[0]], [-om[1], om[0], 0]])
        return np.concatenate([(R @ skew).ravel(), -inv @ np.cross(om, inertia @ om + bias)])

    R0 = Rotation.from_quat(np.array(q)).as_matrix()
    sol = solve_ivp(rhs, (0.0, duration), np.concatenate([R0.ravel(), w]), method="DOP853",
                    rtol=1e-12, atol=1e-14)
    return Rotation.from_matrix(sol.y[:9, -1].reshape(3, 3))


@pytest.mark.parametrize("name,at_least_deg", [("paper-1", 0.005), ("paper-2", 0.05),
                                               ("paper-3", 0.2)])
def test_the_lagrange_law_does_not_pass_through_qT_next(paper_cases, name, at_least_deg):
    """The floors are half the misses REPORT.md states (0.0095, 0.10, 0.39 deg): the test
    asserts the reading (a miss, not a pass), the coast is computed here."""
    case = paper_cases[name]
    sim = simulate_batch([case], "lagrange")[0]
    assert sim.status == "ok"
    reached = _coast(sim.q_T, sim.w_T, case.inertia, case.momentum_bias, case.sample_period)
    target = Rotation.from_quat(np.array(case.qT_next))
    miss = np.degrees((reached.inv() * target).magnitude())
    assert miss > at_least_deg
    assert miss == pytest.approx(sim.err_T_next_deg, rel=1e-6)
    # the miss is the rate error at T: coasting from (q_T, wT) instead lands on qT_next
    own = _coast(sim.q_T, case.wT, case.inertia, case.momentum_bias, case.sample_period)
    assert np.degrees((own.inv() * target).magnitude()) < 1e-3 * miss
