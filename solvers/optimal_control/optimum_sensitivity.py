"""Sensitivity of the optimal cost J* to the case parameters (envelope theorem, CasADi).

At a regular local optimum x*(p) of ``min f(x; p) s.t. g(x; p) in [lbg, ubg]`` the derivative of
the optimal value is the partial derivative of the Lagrangian (envelope theorem)::

    d f*/dp = d/dp [ f(x; p) + lam_g^T g(x; p) ] at (x*, lam_g*),

which IPOPT/CasADi return as the ``lam_p`` output of ``nlpsol`` (sign checked against finite
differences in tests/test_sensitivity.py: ``d f*/dp = -lam_p`` in CasADi's convention, see
:data:`LAM_P_SIGN`). The NLP is :mod:`solvers.optimal_control.transcriptions.lgr` (not modified here), whose
parameters are scaled (:mod:`solvers.optimal_control.problem`): ``p = [I/I_c, h T/I_c, q0, T w0,
+-qT, T wT, (I/I_c)^-1]`` with ``I_c = trace(I)/3`` (the LGR NLP does not use the last, derived
field, whose multiplier is zero),
and ``J* = I_c^2 / T^3 f*``. The chain rule to physical parameters theta is

    dJ*/dtheta = d(I_c^2/T^3)/dtheta f* + I_c^2/T^3 (d f*/dp) . dp/dtheta,

with ``dp/dtheta`` by central differences of :func:`scaled_parameters` (a rational map, so the
differences are exact to rounding).

Parameters reported (SI, radians; J* in N^2 m^2 s):

* ``inertia[i]`` -- principal moment I_ii (kg m^2), other entries fixed;
* ``duration`` -- T (s) with (q0, w0, qT, wT) fixed;
* ``w0[i]``, ``wT[i]`` -- body-rate components (rad/s);
* ``q0_rot[i]``, ``qT_rot[i]`` -- small body-frame rotation ``q (x) exp(eps e_i)`` of the
  initial / target attitude (rad); quaternions ``[x, y, z, w]``, inertial to body;
* ``bias[i]`` -- momentum bias (N m s).

The optimum is re-solved once, warm-started from the given optimum's trajectory on the mesh of
its certification (a few IPOPT iterations), to obtain the multipliers.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..core.actuator import ActuatorLimit
from ..core.attitude import quat_multiply
from .guesses import trajectory_to_lgr
from .options import OptimumOptions
from .problem import ControlBound, Scale, scaled_parameters
from .slew_problem import as_problem
from .transcriptions.lgr import get_lgr

__all__ = ["optimum_sensitivity", "resolve_J", "format_markdown", "PARAMETERS", "LAM_P_SIGN",
           "bound_parameters"]

#: ``d f*/dp = LAM_P_SIGN * lam_p`` (CasADi's Lagrangian is f + lam_g^T g, lam_p = -grad_p L? ;
#: fixed by the finite-difference test).
LAM_P_SIGN = -1.0

PARAMETERS = tuple([f"inertia[{i}]" for i in range(3)] + ["duration"]
                   + [f"w0[{i}]" for i in range(3)] + [f"wT[{i}]" for i in range(3)]
                   + [f"q0_rot[{i}]" for i in range(3)] + [f"qT_rot[{i}]" for i in range(3)]
                   + [f"bias[{i}]" for i in range(3)])


def _physical(case, sign):
    limit = getattr(case, "actuator", None)
    return dict(inertia=np.array(case.inertia, float), bias=np.array(case.momentum_bias, float),
                T=float(case.duration), q0=np.array(case.q0, float), w0=np.array(case.w0, float),
                qT=sign * np.array(case.qT, float), wT=np.array(case.wT, float),
                max_torque=None if limit is None else np.atleast_1d(
                    np.asarray(limit.value, dtype=float)))


def bound_parameters(case) -> tuple:
    """The actuator-limit parameters of a case (N m).

    Parameters
    ----------
    case : Case
        The slew and its ``actuator`` (or None).

    Returns
    -------
    tuple of str
        ``("max_torque",)`` for a norm bound, ``("max_torque[0]", "max_torque[1]",
        "max_torque[2]")`` for a box (body axes), ``()`` without a limit.
    """
    limit = getattr(case, "actuator", None)
    if limit is None:
        return ()
    return ("max_torque",) if limit.kind == "norm" else tuple(f"max_torque[{i}]"
                                                               for i in range(3))


def _perturb(phys, name, eps):
    """Copy of the physical parameters with ``name`` moved by ``eps`` (see module docstring)."""
    d = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in phys.items()}
    base, _, idx = name.partition("[")
    i = int(idx[:-1]) if idx else None
    if base == "inertia":
        d["inertia"][i, i] += eps
    elif base == "duration":
        d["T"] += eps
    elif base in ("w0", "wT", "bias"):
        d[base][i] += eps
    elif base == "max_torque" and d["max_torque"] is not None:
        d["max_torque"][0 if i is None else i] += eps
    elif base in ("q0_rot", "qT_rot"):
        key = base[:2]
        e = np.zeros(3)
        e[i] = eps
        # exp(eps e_i) to first order and beyond: exact half-angle quaternion
        dq = np.concatenate([np.sin(eps / 2) * e / (eps if eps else 1.0), [np.cos(eps / 2)]])
        d[key] = quat_multiply(d[key], dq)
    else:
        raise ValueError(f"unknown parameter {name!r}; valid: {', '.join(PARAMETERS)}")
    return d


def _scaled(phys):
    p, ic = scaled_parameters(phys["inertia"], phys["bias"], phys["T"], phys["q0"], phys["w0"],
                              phys["qT"], phys["wT"])
    return p, ic**2 / phys["T"] ** 3


def _bound(phys):
    """The scaled control bound of the physical parameters (it depends on T and I too)."""
    if phys["max_torque"] is None:
        return None
    m = phys["max_torque"]
    limit = ActuatorLimit.from_value(float(m[0]) if m.size == 1 else list(m))
    return ControlBound.from_actuator(limit, Scale.of(phys["inertia"], phys["T"]))


def _step(phys, name):
    base = name.partition("[")[0]
    if base == "inertia":
        return 1e-6 * Scale.of(phys["inertia"], phys["T"]).inertia
    if base == "duration":
        return 1e-6 * phys["T"]
    if base in ("w0", "wT"):
        return 1e-6 / phys["T"]
    if base == "bias":
        return 1e-6 * Scale.of(phys["inertia"], phys["T"]).inertia / phys["T"]
    if base == "max_torque":
        return 1e-6 * float(np.max(phys["max_torque"]))
    return 1e-6


def _setup(problem, optimum):
    """The re-solve of an optimum: its LGR NLP (the problem's bound variant), warm start and
    target sign."""
    data = optimum.to_dict()
    opts = dict(data.get("options") or {})
    opts["windings"] = tuple(opts.get("windings", (0,)))
    options = OptimumOptions(**{k: v for k, v in opts.items()
                                if k in {f.name for f in dataclasses.fields(OptimumOptions)}})
    meshes = (data.get("certification") or {}).get("meshes") or []
    N = int(meshes[-1]["N"]) if meshes else options.mesh_intervals
    tr = get_lgr(N, options.degree, options.ipopt_options(), bound_kind=problem.bound_kind)
    x0, _ = trajectory_to_lgr(tr, optimum.trajectory, problem.case)
    sign = int(data.get("sign") or 1)
    return tr, x0, sign


def _solve(tr, x0, p, bound=None):
    lbg, ubg = tr.constraint_bounds(bound)
    sol = tr.solver(x0=x0, p=p, lbg=lbg, ubg=ubg)
    stats = tr.solver.stats()
    ok = bool(stats.get("success", False))
    return (float(sol["f"]), np.array(sol["x"]).ravel(), np.array(sol["lam_p"]).ravel(), ok,
            str(stats.get("return_status")), np.array(sol["lam_g"]).ravel())


def _bound_rows(tr, bound):
    """``(lbg, ubg)`` of the control-bound rows (zero-size without a bound), infinite entries
    replaced by 0 so that their differences vanish."""
    lbg, ubg = tr.constraint_bounds(bound)
    m = tr.n_base_constraints
    return np.nan_to_num(lbg[m:], neginf=0.0), np.nan_to_num(ubg[m:], posinf=0.0)


def resolve_J(case, optimum, name=None, eps=0.0, x0=None, terminal=None):
    """J* re-solved (warm start) with parameter ``name`` moved by ``eps``: the local optimum
    function J*(theta) whose derivative :func:`optimum_sensitivity` returns.

    The re-solve uses the LGR NLP on the last mesh listed in the optimum's certification
    (``certification["meshes"]``; the search mesh of its options if there is none), the
    optimum's degree and IPOPT options and its target sign (the same local problem), with the
    case's own target (qT, wT) or ``terminal``.

    Parameters
    ----------
    case : SlewProblem or Case
        The slew whose optimum ``optimum`` is, as its problem (a case is taken as
        :meth:`~.slew_problem.SlewProblem.from_case`); the perturbations move the physical
        parameters of its case.
    optimum : OptimumResult or CachedOptimum
        The solved optimum of ``case``: its options, certification meshes, sign and (unless
        ``x0`` is given) trajectory, the warm start.
    name : str or None, optional
        One of :data:`PARAMETERS` (see the module docstring); None re-solves the unperturbed
        case.
    eps : float, optional
        The change of ``name``, in its unit: kg m^2 (``inertia``), s (``duration``), rad/s
        (``w0``, ``wT``), rad (``q0_rot``, ``qT_rot``, body-frame rotations), N m s
        (``bias``). Ignored when ``name`` is None.
    x0 : ndarray, optional
        Initial decision vector on that mesh (scaled variables); by default the optimum's
        trajectory interpolated onto it.
    terminal : (q_T, w_T), optional
        Another terminal state (quaternion ``[x, y, z, w]`` inertial to body, body rate
        rad/s), e.g. the state a law reached: the matched optimum near this one. Its quaternion
        takes the sign nearest the optimum's target sign, so the local problem stays the same.

    Returns
    -------
    float
        The re-solved J* (N^2 m^2 s).

    Raises
    ------
    RuntimeError
        If IPOPT does not report success.
    ValueError
        If ``name`` is not one of :data:`PARAMETERS`.
    """
    problem = as_problem(case)
    tr, xw, sign = _setup(problem, optimum)
    phys = _physical(problem.case, sign)
    if terminal is not None:
        q_T = np.asarray(terminal[0], float)
        phys["qT"] = q_T if q_T @ phys["qT"] >= 0 else -q_T
        phys["wT"] = np.asarray(terminal[1], float)
    if name is not None:
        phys = _perturb(phys, name, eps)
    p, jfac = _scaled(phys)
    f, x, _, ok, status, _ = _solve(tr, xw if x0 is None else x0, p, _bound(phys))
    if not ok:
        raise RuntimeError(f"re-solve failed: {status}")
    return f * jfac


def optimum_sensitivity(case, optimum, parameters=None):
    """dJ*/dtheta of a solved optimum (see the module docstring).

    With an actuator limit the NLP is the bounded one, and the scaled bound
    ``U_max = M_max T^2 / I_c`` moves with T, the inertia and the limit itself: its rows enter
    the envelope theorem through their multipliers, ``d f*/d bound_i = -lam_g_i`` (the active
    side of each row), added to the ``lam_p`` term.

    Parameters
    ----------
    case : SlewProblem or Case
        The slew, as its problem (a case is taken as
        :meth:`~.slew_problem.SlewProblem.from_case`).
    optimum : OptimumResult or CachedOptimum
        The certified optimum of ``case`` (its trajectory is the warm start).
    parameters : sequence of str, optional
        Default :data:`PARAMETERS` plus the case's :func:`bound_parameters` (``max_torque``,
        N m).

    Returns
    -------
    dict
        ``J`` (re-solved J*), ``N`` (mesh), ``status``, ``gradient`` {name: dJ*/dtheta},
        ``elasticity`` {name: theta/J* dJ*/dtheta} where theta != 0, and the units.
    """
    problem = as_problem(case)
    case = problem.case
    if parameters is None:
        parameters = PARAMETERS + bound_parameters(case)
    tr, x0, sign = _setup(problem, optimum)
    phys = _physical(case, sign)
    p, jfac = _scaled(phys)
    f, x, lam_p, ok, status, lam_g = _solve(tr, x0, p, _bound(phys))
    dfdp = LAM_P_SIGN * lam_p
    lam_bound = lam_g[tr.n_base_constraints:]
    grad, elas = {}, {}
    for name in parameters:
        h = _step(phys, name)
        plus, minus = _perturb(phys, name, h), _perturb(phys, name, -h)
        pp, jp = _scaled(plus)
        pm, jm = _scaled(minus)
        dpdt = (pp - pm) / (2 * h)
        djfac = (jp - jm) / (2 * h)
        dfdt = dfdp @ dpdt
        if lam_bound.size:
            (lp, up), (lm, um) = _bound_rows(tr, _bound(plus)), _bound_rows(tr, _bound(minus))
            dbound = np.where(lam_bound > 0, up - um, lp - lm) / (2 * h)  # the active side
            dfdt -= float(lam_bound @ dbound)
        grad[name] = float(djfac * f + jfac * dfdt)
        base, _, idx = name.partition("[")
        theta = {"inertia": lambda i: phys["inertia"][i, i], "duration": lambda i: phys["T"],
                 "w0": lambda i: phys["w0"][i], "wT": lambda i: phys["wT"][i],
                 "bias": lambda i: phys["bias"][i],
                 "max_torque": lambda i: phys["max_torque"][i]}.get(base)
        if theta is not None:
            val = float(theta(int(idx[:-1]) if idx else 0))
            if val != 0:
                elas[name] = grad[name] * val / (f * jfac)
    return {"case": case.name, "case_sha256": case.sha256, "J": f * jfac, "N": tr.N,
            "degree": tr.degree, "sign": sign, "converged": ok, "status": status,
            "gradient": grad, "elasticity": elas,
            "units": "J* in N^2 m^2 s; per kg m^2, s, rad/s, rad, N m s, N m"}


def format_markdown(sens) -> str:
    """A Markdown table of a sensitivity result.

    Parameters
    ----------
    sens : dict
        As returned by :func:`optimum_sensitivity` (``case``, ``J``, ``N``, ``degree``,
        ``status``, ``gradient``, ``elasticity``).

    Returns
    -------
    str
        A caption line (case, J* in N^2 m^2 s, mesh, solver status), a blank line and a table
        with one row per parameter: dJ*/dtheta (units of the module docstring: J* per unit of
        theta) and the elasticity ``(theta / J*) dJ*/dtheta``, ``-`` where there is none
        (theta = 0, or a rotation parameter). No trailing newline.
    """
    lines = [f"dJ*/dtheta for `{sens['case']}` (J* = {sens['J']:.8g} N^2 m^2 s, LGR mesh "
             f"N = {sens['N']}, degree {sens['degree']}; {sens['status']})", "",
             "| parameter theta | dJ*/dtheta | elasticity (theta/J*) dJ*/dtheta |",
             "|---|---:|---:|"]
    for k, v in sens["gradient"].items():
        e = sens["elasticity"].get(k)
        lines.append(f"| {k} | {v:.6g} | {'-' if e is None else f'{e:.4g}'} |")
    return "\n".join(lines)
