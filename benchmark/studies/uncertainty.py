"""Seeded draws of what a spacecraft does not know: its inertia, its momentum bias, its actuator.

A draw turns a case (the truth: its ``[body]``, integrated by the simulators and the body the
optimum is computed for) into the same case with a **model** (what the laws believe:
:meth:`solvers.core.case.Case.with_model`) and an **actuator error** (the truth's actuator:
:meth:`solvers.core.case.Case.with_actuator_error`), plus the seed of its measurement noise.
The truth itself never changes, so every draw of a case shares its certified optimum.

How draw ``d`` of a study with seed ``S`` is made (:func:`draw_perturbation`)
---------------------------------------------------------------------------
One generator, ``numpy.random.default_rng([S, d])`` (a ``SeedSequence`` of the two integers),
gives blocks of 15 standard normal numbers ``z``, always all 15 and in this order, whatever
the magnitudes (so that the same seed draws the same ``z`` at every error level: a study's
levels are common random numbers, and so are its laws and its cases):

* ``z[0:3]``, the **principal moments**, through the mass distribution: the truth's
  principal moments ``m_i`` (``I = V diag(m) V^T``; ``V`` the identity for a diagonal truth,
  the moments then in body-axis order, else ``numpy.linalg.eigh``) are those of the principal
  second moments ``s_i = (m_1 + m_2 + m_3)/2 - m_i`` (``s_i = int x_i^2 dm``, which are
  ``>= 0`` exactly when the triangle inequality holds), and the model's are
  ``m_i' = s_j' + s_k'`` with ``s_i' = s_i (1 + c z_i)``. The factor ``c`` makes the
  root-mean-square over the three moments of their 1-sigma relative errors exactly ``F``
  (``--inertia-error``): ``c = F / sqrt(mean_i (s_j^2 + s_k^2) / (s_j + s_k)^2)``, so
  ``c = sqrt(2) F`` for a spherical body (whose moments then each err by ``F``). Perturbing
  the mass distribution rather than the moments keeps every draw a rigid body: a thin plate
  stays a plate, and a near-flat body (the library has many, within 0.25 % of the triangle
  inequality) is not redrawn until its moments happen to be compatible, which would bias
  the draws;
* ``z[3:6]``, the **principal axes**: rotated by the rotation vector ``F z[3:6]`` (rad, 1 sigma
  ``F`` per body axis, so a 5 % error turns the axes by about 2.9 deg per axis): the model's
  inertia is ``I' = R V diag(m') V^T R^T`` (symmetrised), ``R`` the rotation. On a body whose
  moments differ by about their mean, the products of inertia then err by about ``F`` times
  the mean moment, as the moments do; on a spherical body the rotation only turns the axes of
  the perturbed moments;
* ``z[6:9]``, the **momentum bias**: ``h' = h + H z[6:9]`` (N m s, ``--bias-error`` H, 1
  sigma per body axis, absolute: a relative error of a zero bias would be no error);
* ``z[9:12]``, the actuator's **scale factors**: ``s = A z[9:12]`` (``--actuator-scale`` A,
  relative, 1 sigma per axis);
* ``z[12:15]``, its **misalignment**: the rotation vector ``a z[12:15]`` (``a`` =
  ``--actuator-misalignment-deg`` in rad, 1 sigma per axis); delivered torque
  ``diag(1 + s) R_mis M_c`` before saturation (:class:`solvers.core.actuator.ActuatorError`).

A block whose model breaks a rule of a body all the same (:func:`solvers.core.case.
check_body`: positive definite, the triangle inequality unless the case allows unphysical
inertia, ``|h'| / I_min <= 1 rad/s``; a factor ``1 + c z_i <= 0``, some 14 sigma away at 5 %)
or whose actuator error is out of range (a scale factor ``<= -1``) is discarded and the next
block of the same generator is drawn (``attempts`` counts them): every drawn body is a
physical body, or as physical as the truth (paper-3's body is not: its model keeps the same
negative second moment, perturbed). A magnitude of zero leaves its part exact (a
draw with ``F = H = 0`` has no model at all, one with ``A = a = 0`` no actuator error): a
draw of zero perturbation *is* the nominal case, the same object and hash.

The measurement noise of draw ``d`` (``--noise-arcsec``, the loop's noise model,
:mod:`solvers.simulators.loop`) has seed ``S + d``, as the noise study's draws do.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from solvers.core.actuator import ActuatorError
from solvers.core.attitude import quat_from_rotvec, rotation_matrix
from solvers.core.case import CaseError, check_body

from ..errors import InputError

__all__ = ["Uncertainty", "Perturbation", "STANDARD_UNCERTAINTY", "STANDARD_DRAWS",
           "STANDARD_SEED", "draw_perturbation", "perturbed_case", "principal_axes", "describe",
           "second_moments", "moment_scale",
           "MAX_ATTEMPTS", "BLOCK"]

#: Standard normal numbers per block of a draw (see the module docstring for their order).
BLOCK = 15
#: Blocks a draw may discard before it is an error (never reached by physical bodies).
MAX_ATTEMPTS = 1000


@dataclasses.dataclass(frozen=True)
class Uncertainty:
    """One set of 1-sigma errors (module docstring for how each is drawn).

    Attributes
    ----------
    inertia_error : float
        Relative error of each principal moment, and of the principal axes in rad per axis.
    bias_error : float
        Momentum-bias error per body axis (N m s).
    actuator_scale : float
        Actuator scale-factor error per axis (relative).
    actuator_misalignment_deg : float
        Actuator misalignment per axis of its rotation vector (deg).
    noise_arcsec : float
        Star-tracker attitude noise per body axis (arcsec).
    """

    inertia_error: float = 0.0
    bias_error: float = 0.0
    actuator_scale: float = 0.0
    actuator_misalignment_deg: float = 0.0
    noise_arcsec: float = 0.0

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"expected a number, got {value!r}",
                                 field="--" + field.name.replace("_", "-"))
            if not (math.isfinite(value) and value >= 0):
                raise InputError(f"{value!r}: must be finite and >= 0",
                                 field="--" + field.name.replace("_", "-"))
            object.__setattr__(self, field.name, float(value) + 0.0)

    def as_dict(self) -> dict:
        """The errors as recorded in results files (field name -> value)."""
        return dataclasses.asdict(self)

    @property
    def is_random(self) -> bool:
        """Whether any error is non-zero (a level without one is the nominal case, every draw
        the same: a study runs it once)."""
        return any(getattr(self, f.name) for f in dataclasses.fields(self))

    @property
    def label(self) -> str:
        """A short label of the non-zero errors, e.g. ``"inertia 5%, noise 10 arcsec"``."""
        parts = []
        if self.inertia_error:
            parts.append(f"inertia {100 * self.inertia_error:g}%")
        if self.bias_error:
            parts.append(f"bias {self.bias_error:g} N m s")
        if self.actuator_scale:
            parts.append(f"scale {100 * self.actuator_scale:g}%")
        if self.actuator_misalignment_deg:
            parts.append(f"misalignment {self.actuator_misalignment_deg:g} deg")
        if self.noise_arcsec:
            parts.append(f"noise {self.noise_arcsec:g} arcsec")
        return ", ".join(parts) or "nominal"


#: The standard uncertainty of ``slewbench leaderboard --uncertainty standard`` (why these
#: values: docs/robustness.md): 5 % inertia (moments and axes), an exact momentum bias, 1 %
#: actuator scale factor, 0.1 deg misalignment, 10 arcsec star-tracker noise, all 1 sigma.
STANDARD_UNCERTAINTY = Uncertainty(inertia_error=0.05, bias_error=0.0, actuator_scale=0.01,
                                   actuator_misalignment_deg=0.1, noise_arcsec=10.0)
#: Seeded draws per case of the standard robust leaderboard, and their seed.
STANDARD_DRAWS = 16
STANDARD_SEED = 1


@dataclasses.dataclass(frozen=True)
class Perturbation:
    """What one draw changes (module docstring); ``None`` fields are exact.

    Attributes
    ----------
    draw : int
        The draw index ``d``.
    noise_seed : int
        Seed of its measurement noise (``S + d``).
    model_inertia : ndarray, shape (3, 3), or None
        The model's inertia (kg m^2, body axes).
    model_momentum_bias : ndarray, shape (3,), or None
        The model's momentum bias (N m s).
    actuator_scale : ndarray, shape (3,), or None
        Scale-factor errors per axis (relative).
    actuator_misalignment : ndarray, shape (3,), or None
        Misalignment rotation vector (rad, body axes).
    attempts : int
        Blocks drawn (1 + the discarded ones).
    """

    draw: int
    noise_seed: int
    model_inertia: np.ndarray | None = None
    model_momentum_bias: np.ndarray | None = None
    actuator_scale: np.ndarray | None = None
    actuator_misalignment: np.ndarray | None = None
    attempts: int = 1

    def as_dict(self) -> dict:
        """JSON-ready record: the model, the actuator error (deg) and what they amount to.

        Returns
        -------
        dict
            The fields (arrays as lists; the misalignment in deg as
            ``actuator_misalignment_deg``).
        """
        out = {"draw": self.draw, "noise_seed": self.noise_seed, "attempts": self.attempts}
        for key in ("model_inertia", "model_momentum_bias", "actuator_scale"):
            value = getattr(self, key)
            out[key] = None if value is None else np.asarray(value).tolist()
        out["actuator_misalignment_deg"] = (None if self.actuator_misalignment is None else
                                            np.degrees(self.actuator_misalignment).tolist())
        return out


def principal_axes(inertia):
    """Principal moments and axes ``(m, V)`` with ``inertia = V diag(m) V^T``.

    Parameters
    ----------
    inertia : array_like, shape (3, 3)
        Symmetric inertia (kg m^2, body axes).

    Returns
    -------
    m : ndarray, shape (3,)
        Principal moments: the diagonal in body-axis order for a diagonal matrix, else
        ascending.
    V : ndarray, shape (3, 3)
        Orthonormal axes as columns: the identity for a diagonal matrix.
    """
    inertia = np.asarray(inertia, dtype=float)
    if np.all(inertia[~np.eye(3, dtype=bool)] == 0.0):
        return np.diag(inertia).copy(), np.eye(3)
    m, V = np.linalg.eigh(0.5 * (inertia + inertia.T))
    return m, V


def second_moments(moments) -> np.ndarray:
    """Principal second moments ``s_i = (m_1 + m_2 + m_3)/2 - m_i`` of principal moments.

    Parameters
    ----------
    moments : array_like, shape (3,)
        Principal moments (kg m^2).

    Returns
    -------
    ndarray, shape (3,)
        ``s_i = int x_i^2 dm`` (kg m^2): all ``>= 0`` exactly for moments that obey the
        triangle inequality; ``m_i = s_j + s_k``.
    """
    m = np.asarray(moments, dtype=float)
    return 0.5 * np.sum(m) - m


def moment_scale(moments, F) -> float:
    """The factor ``c`` of the second moments' errors that gives the moments an rms 1-sigma
    relative error of ``F`` (module docstring).

    Parameters
    ----------
    moments : array_like, shape (3,)
        Principal moments (kg m^2).
    F : float
        The relative inertia error.

    Returns
    -------
    float
    """
    s = second_moments(moments)
    share = [(s[j] ** 2 + s[k] ** 2) / (s[j] + s[k]) ** 2
             for j, k in ((1, 2), (0, 2), (0, 1))]
    return float(F / math.sqrt(np.mean(share)))


def _model_inertia(inertia, F, z_moments, z_axes):
    """The model inertia of one block, or None if a second moment would change sign."""
    m, V = principal_axes(inertia)
    factor = 1.0 + moment_scale(m, F) * z_moments
    if np.any(factor <= 0.0):
        return None
    s = second_moments(m) * factor
    model_moments = np.sum(s) - s  # m_i' = s_j' + s_k'
    R = rotation_matrix(quat_from_rotvec(F * z_axes))
    axes = R @ V
    model = axes @ np.diag(model_moments) @ axes.T
    return 0.5 * (model + model.T)


def draw_perturbation(case, uncertainty, seed, draw) -> Perturbation:
    """Draw ``draw`` of a study with seed ``seed`` (module docstring).

    Parameters
    ----------
    case : Case
        The truth (its model and actuator error, if any, are ignored).
    uncertainty : Uncertainty
        The 1-sigma errors.
    seed : int
        The study's seed ``S >= 0``.
    draw : int
        The draw index ``d >= 0``.

    Returns
    -------
    Perturbation

    Raises
    ------
    RuntimeError
        If :data:`MAX_ATTEMPTS` blocks in a row break a rule (an error so large that almost
        no draw is a body).
    """
    rng = np.random.default_rng([int(seed), int(draw)])
    u = uncertainty
    with_model = bool(u.inertia_error or u.bias_error)
    with_actuator = bool(u.actuator_scale or u.actuator_misalignment_deg)
    for attempt in range(1, MAX_ATTEMPTS + 1):
        z = rng.standard_normal(BLOCK)
        inertia = bias = scale = tilt = None
        if with_model:
            inertia = (_model_inertia(case.inertia, u.inertia_error, z[0:3], z[3:6])
                       if u.inertia_error else np.array(case.inertia, dtype=float))
            if inertia is None:
                continue
            bias = np.asarray(case.momentum_bias, dtype=float) + u.bias_error * z[6:9]
            try:
                check_body(inertia, bias, case.allow_unphysical_inertia)
            except CaseError:
                continue
        if with_actuator:
            scale = u.actuator_scale * z[9:12]
            tilt = math.radians(u.actuator_misalignment_deg) * z[12:15]
            try:
                ActuatorError.from_values(scale, tilt)
            except ValueError:
                continue
        return Perturbation(draw=int(draw), noise_seed=int(seed) + int(draw),
                            model_inertia=inertia, model_momentum_bias=bias,
                            actuator_scale=scale, actuator_misalignment=tilt, attempts=attempt)
    raise RuntimeError(f"{case.name}: no physical body in {MAX_ATTEMPTS} draws of "
                       f"{uncertainty.label} (draw {draw})")


def perturbed_case(case, perturbation):
    """The truth of ``case`` with the draw's model and actuator error.

    Parameters
    ----------
    case : Case
        The truth.
    perturbation : Perturbation
        From :func:`draw_perturbation`.

    Returns
    -------
    Case
        ``case`` itself for a draw that perturbs nothing; otherwise the same truth (bit for
        bit) with :attr:`~solvers.core.case.Case.model` and
        :attr:`~solvers.core.case.Case.actuator_error` set.
    """
    p = perturbation
    out = case
    if p.model_inertia is not None or p.model_momentum_bias is not None:
        out = out.with_model(p.model_inertia, p.model_momentum_bias)
    if p.actuator_scale is not None or p.actuator_misalignment is not None:
        out = out.with_actuator_error(p.actuator_scale, p.actuator_misalignment)
    return out


def describe(case, perturbation) -> dict:
    """:meth:`Perturbation.as_dict` with the relative errors it amounts to.

    Parameters
    ----------
    case : Case
        The truth.
    perturbation : Perturbation

    Returns
    -------
    dict
        Also ``model_moment_errors`` (the model's principal moments against the truth's,
        both ascending, relative; ``None`` without a model inertia) and
        ``actuator_misalignment_angle_deg`` (the misalignment's angle).
    """
    out = perturbation.as_dict()
    p = perturbation
    if p.model_inertia is None:
        out["model_moment_errors"] = None
    else:
        truth = np.linalg.eigvalsh(np.asarray(case.inertia, dtype=float))
        model = np.linalg.eigvalsh(np.asarray(p.model_inertia, dtype=float))
        out["model_moment_errors"] = (model / truth - 1.0).tolist()
    out["actuator_misalignment_angle_deg"] = (
        None if p.actuator_misalignment is None
        else math.degrees(float(np.linalg.norm(p.actuator_misalignment))))
    return out
