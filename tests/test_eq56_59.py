"""The law's desired trajectory (Eqs 56-58) and torque (Eq 59) against independent checks.

* Eqs 57-58 as printed put the time derivative on the constant coefficients (delta phi_{k|k},
  delta phi_{k|N}) instead of on the basis functions r~_{k|k}, r~_{k|N}. The implemented rate
  and acceleration must be the time derivatives of the implemented Eq 56: checked by central
  finite differences in the local time s (step 1e-4 s; truncation ~1e-8 relative).
* Eq 59 as printed reads I w^ (the rate) where Euler's equation (Eq 53) needs I w^' (the
  acceleration). With the acceleration, a spherical body without bias follows the desired
  acceleration exactly between measurements (w' = w^'), which is checked on paper case 2.
"""

import numpy as np
import pytest

from solvers.core.attitude import accel_from_rotvec, quat_from_rotvec, quat_multiply, rate_from_rotvec
from solvers.laws.lagrange import lagrange_command, lagrange_plan
from solvers.simulators.simulate import simulate


def _plan(rng):
    q_k = quat_from_rotvec(rng.normal(size=3))
    q_prev = quat_multiply(q_k, quat_from_rotvec(0.02 * rng.normal(size=3)))
    qT = quat_multiply(q_k, quat_from_rotvec(1.2 * rng.normal(size=3) / 3))
    qT_next = quat_multiply(qT, quat_from_rotvec(0.03 * rng.normal(size=3)))
    return lagrange_plan(q_k, q_prev, qT, qT_next, 1.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_eq57_58_are_time_derivatives_of_eq56(seed):
    rng = np.random.default_rng(seed)
    plan = _plan(rng)
    inertia, bias = np.diag([3.0, 2.0, 1.5]), np.zeros(3)
    remaining, dt, h = 40.0, 1.0, 1e-4
    for s in (0.2, 0.5, 0.9):
        # lagrange_command returns (torque, w_hat, w_hat_dot, phi); phi' and phi'' are checked
        # through phi by differences, and w_hat against Eq 3 of the differenced phi
        phis = [lagrange_command(s + k * h, remaining, dt, plan, inertia, bias)[3]
                for k in (-1, 0, 1)]
        phi_d_fd = (phis[2] - phis[0]) / (2 * h)
        phi_dd_fd = (phis[2] - 2 * phis[1] + phis[0]) / h**2
        _, w_hat, w_hat_dot, phi = lagrange_command(s, remaining, dt, plan, inertia, bias)
        np.testing.assert_allclose(w_hat, rate_from_rotvec(phi, phi_d_fd), rtol=0, atol=1e-9)
        np.testing.assert_allclose(w_hat_dot, accel_from_rotvec(phi, phi_d_fd, phi_dd_fd),
                                   rtol=0, atol=1e-6)


def test_eq59_uses_the_desired_acceleration(paper_cases):
    sim = simulate(paper_cases["paper-2"], "lagrange")
    h = sim.history
    ok = np.all(np.isfinite(h["w_dot_des"]), axis=1)
    scale = np.max(np.abs(h["w_dot_des"][ok]))
    assert np.max(np.abs(h["w_dot"][ok] - h["w_dot_des"][ok])) < 1e-12 * scale
