"""The paper's small-angle series (Eqs 6 and 7) against the exact kinematics, in 40-digit arithmetic.

Reference (independent of slewbench's code): the body rate of Eq 3 typed from the paper,
evaluated with mpmath at 40 significant digits along the path phi(t) = phi0 + b t + c t^2 / 2,
and differentiated in t by mpmath's high-precision numerical differentiation. Eq 3 is exact
(checked against finite differences of R = exp([phi x]) in tests/test_attitude.py), so this
gives the exact w and w' at t = 0.

The orders are measured, not assumed: the residual of each series is evaluated at phi0 = h a
for h = 1e-1 ... 1e-3 and the slope of log(residual) against log(h) is fitted.

* Eq 6 (w): residual of order phi^3 (slope 3).
* Eq 7 (w') as printed, with the term (phi phi_dot / 6)(u x phi_dot): residual of order phi
  (slope 1) -- an erratum.
* Eq 7 corrected, (phi^2 phi_dot / 12)(u x phi_dot) instead: residual of order phi^3 (slope 3).
  Here phi_dot = u . phi_dot is the rate of the angle, as in Eq 4.
"""

import mpmath as mp
import numpy as np

mp.mp.dps = 40

A = [mp.mpf("0.6"), mp.mpf("-0.3"), mp.mpf("0.74")]   # direction of phi0 (not unit)
B = [mp.mpf("0.21"), mp.mpf("0.47"), mp.mpf("-0.33")]  # phi_dot, O(1)
C = [mp.mpf("-0.12"), mp.mpf("0.08"), mp.mpf("0.29")]  # phi_ddot, O(1)
H = [mp.mpf(10) ** (-k) for k in (1, 1.5, 2, 2.5, 3)]


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def _add(*terms):
    return [sum(v[i] for v in terms) for i in range(3)]


def _scale(s, v):
    return [s * x for x in v]


def _eq3(phi, phid):
    """Paper Eq 3 as printed: w = [1 - sin/phi](u.phid) u + [sin/phi] phid + [(cos-1)/phi] u x phid."""
    ang = mp.sqrt(_dot(phi, phi))
    u = _scale(1 / ang, phi)
    s = mp.sin(ang) / ang
    return _add(_scale((1 - s) * _dot(u, phid), u), _scale(s, phid),
                _scale((mp.cos(ang) - 1) / ang, _cross(u, phid)))


def _exact(h):
    phi0 = _scale(h, A)

    def path(t):
        return [phi0[i] + B[i] * t + C[i] * t * t / 2 for i in range(3)]

    def rate(t):
        return [B[i] + C[i] * t for i in range(3)]

    w = _eq3(phi0, B)
    wdot = [mp.diff(lambda t, i=i: _eq3(path(t), rate(t))[i], 0) for i in range(3)]
    return phi0, w, wdot


def _eq6(phi, phid):
    ang = mp.sqrt(_dot(phi, phi))
    u = _scale(1 / ang, phi)
    return _add(phid, _scale(-ang / 2, _cross(u, phid)),
                _scale(ang ** 2 / 6, _add(_scale(_dot(u, phid), u), _scale(-1, phid))))


def _eq7(phi, phid, phidd, corrected):
    ang = mp.sqrt(_dot(phi, phi))
    u = _scale(1 / ang, phi)
    rate_of_angle = _dot(u, phid)
    coefficient = ang ** 2 * rate_of_angle / 12 if corrected else ang * rate_of_angle / 6
    return _add(phidd, _scale(-ang / 2, _cross(u, phidd)),
                _scale(ang ** 2 / 6, _cross(u, _cross(u, phidd))),
                _scale(coefficient, _cross(u, phid)),
                _scale(ang / 6, _cross(phid, _cross(u, phid))))


def _slope(values):
    x = np.log10([float(h) for h in H])
    y = np.log10([float(v) for v in values])
    return float(np.polyfit(x, y, 1)[0])


def _norm(v):
    return mp.sqrt(_dot(v, v))


def test_eq6_residual_is_third_order():
    res = []
    for h in H:
        phi0, w, _ = _exact(h)
        res.append(_norm(_add(w, _scale(-1, _eq6(phi0, B)))))
    assert abs(_slope(res) - 3.0) < 0.05


def test_eq7_as_printed_first_order_corrected_third_order():
    printed, corrected = [], []
    for h in H:
        phi0, _, wdot = _exact(h)
        printed.append(_norm(_add(wdot, _scale(-1, _eq7(phi0, B, C, False)))))
        corrected.append(_norm(_add(wdot, _scale(-1, _eq7(phi0, B, C, True)))))
    assert abs(_slope(printed) - 1.0) < 0.05
    assert abs(_slope(corrected) - 3.0) < 0.05
    # the printed term is the whole first-order residual: removing it leaves O(phi^3)
    assert float(corrected[-1]) < 1e-6 * float(printed[-1])
