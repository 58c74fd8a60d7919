"""Model 3: R-110's closed form (Buglia et al. 1961, eqs. 13 to 32), re-derived (docs/r110-derivation.md).

R-110 makes the linear model (``spinopt.linear``) integrable with four approximations:

1. ``I_x/I`` and ``c = c'/I`` constant (eq. 13), so ``n = (I_x/I) p0`` is constant;
2. ``M/I = M0 e^{k t}`` per moment source (eq. 14; eq. 32 for the principal-axis misalignment);
3. ``T/(m V) = k1 e^{k2 t}`` (eq. 23), ``kbar = k1/k2``;
4. ``e^{k2 t} e^{kbar e^{k2 t}} ~ C1bar e^{C2bar t}`` (eq. 24).

Re-derivation (complex pairs, non-rolling axes, conventions of docs/conventions.md):

* eq. 15: ``dw/dt = lambda w + sum_j m_j e^{kappa_j t}`` with ``lambda = -c + i n`` and
  ``kappa_j = k_j + i p0``; the moment sources are the thrust misalignment (``m = -i M0 delta
  e^{i phi}``, ``M0`` the fit of ``l T / I``), the thrust offset (``-i M0 d e^{i phi}``, fit of
  ``T / I``; an extension, R-110 has no offset) and the principal-axis misalignment
  (``-i p0^2 M0 eps e^{i phi}``, fit of ``(I_x(0) - I(0)) / I(t)``, eqs. 30 to 32 with the
  product of inertia held constant); each has its own fit and azimuth and they superpose.
* eqs. 16, 17: ``w = (w0 - sum W_j) e^{lambda t} + sum W_j e^{kappa_j t}``,
  ``W_j = m_j / ((c + k_j) + i (p0 - n)) = C2 - i C1``; written as
  ``w = w0 e^{lambda t} + sum m_j t exp[lambda t, kappa_j t]``.
* eqs. 18 to 20: ``X = -i int w = -i (w0 t exp[0, lambda t] + sum m_j t^2 exp[0, lambda t,
  kappa_j t])``; R-110's ``theta + i psi = int w = i X`` and ``A, B, D, E`` are the real and
  imaginary parts of ``W/kappa`` and ``-(w0 - W)/lambda``.
* eqs. 21, 22 and 24: ``Y(t) = e^{-kbar e^{k2 t}} k1 C1bar int_0^t e^{C2bar s} (X + u e^{i p0 s}) ds``
  (``u = delta e^{i phi}`` the side force): the integrating factor of ``dY/dt = a (X + u e^{i p0 t}
  - Y)`` with ``a = k1 e^{k2 t}`` is ``e^{kbar e^{k2 t}}``, and eq. 24 replaces the weight
  ``a(s) e^{kbar e^{k2 s}} = k1 e^{k2 s} e^{kbar e^{k2 s}}``. The normalisation matters: at ``s = 0``
  that weight is ``k1 e^{kbar}``, so ``C1bar`` is about ``e^{kbar}`` (not 1), and the prefactor
  ``e^{-kbar e^{k2 t}}`` then makes ``Y`` respond to a steady tilt ``X`` as
  ``X (1 - e^{-int a}) = X (1 - V0/V(t))``. This module fits the same weight divided by
  ``e^{kbar}`` and uses ``e^{-kbar (e^{k2 t} - 1)}`` (identical, and free of overflow for small k2).
* eqs. 25, 26 (garbled in the OCR, re-derived): the integral is a sum of terms
  ``a_j (e^{(C2bar + lambda_j) t} - 1) / (C2bar + lambda_j)`` with ``lambda_j`` in
  ``{k + i p0, -c + i n, 0, i p0}``; compactly
  ``Y = k1 C1bar e^{-kbar e^{k2 t}} [-i w0 t^2 exp[0, C2 t, (C2 + lambda) t]
  - i sum_j m_j t^3 exp[0, C2 t, (C2 + lambda) t, (C2 + kappa_j) t] + u t exp[0, (C2 + i p0) t]]``.
  Real part ``lambda`` (eq. 26 up to R-110's sign convention), imaginary part ``gamma`` (eq. 25).
* eq. 27: ``sigma = |Y|``.

The divided differences ``exp[...]`` (``linear.ExpDividedDifferences``) are exact and stable in
every removable singularity: ``k = 0``, ``c = 0``, ``p0 = 0``, ``C2bar + lambda_j = 0`` and zero
disturbances give the limit, not NaN. True resonance (``I_x/I`` within ``RESONANCE_TOLERANCE`` of 1
with ``c + k`` as small: R-110's eq. 17 denominators ``(c + k)^2 + (p0 - n)^2`` vanish at every
spin) raises ``SpinoptError``.

Fits are made from the vehicle's tables (``fit``): ``least_squares`` in log space over the burn
(uniform samples) or ``ignition`` (exact value and log-slope at t = 0); ``inertia_ratio``:
``ignition`` or ``mean`` (time mean over the burn) for the constant ``I_x/I`` and ``c``. They change
the answer by several per cent; the result reports them, the fitted constants and the fit errors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .._compat import trapezoid
from ..checks import check_choice, check_spin_rates
from ..disturbances import DISTURBANCE_BY_NAME, DISTURBANCES
from ..errors import SpinoptError
from ..options import R110_FIT_METHODS as FIT_METHODS
from ..options import R110_INERTIA_RATIOS as INERTIA_RATIO_OPTIONS
from ..vehicle import DISTURBANCE_NAMES, PARAM_INDEX, PARAM_NAMES, Disturbances, Vehicle, check_vehicle
from .complex import Cx, cabs, cexp
from .divided_differences import ExpDividedDifferences, exprel
from .exponential_fit import ExponentialFit, _exp_fit, _log_slope_at_ignition  # noqa: F401  (the fits R110Fit holds)
from .reference import apply_to_surrogate, surrogate_sigma
from .results import ModelRun, ModelSweep, RunInfo, history_points
from .validity import point_warnings, sweep_warnings

# Uniform samples over the burn for the least-squares fits and the fit-error checks.
FIT_SAMPLES = 401
# A fit whose worst relative error over the burn exceeds this is reported in the warnings: the
# closed form inherits the error (docs/models.md: the fits alone move sigma by several per cent).
FIT_ERROR_LIMIT = 0.10
# R-110's own validity limit: good where I_x/I is nearly constant (its spherical motor, 0.82 to
# 0.32, was only order-of-magnitude right). Relative variation above this is reported.
INERTIA_RATIO_VARIATION_LIMIT = 0.10
# Jet damping c = c'/I taken constant: relative variation above this is reported.
DAMPING_VARIATION_LIMIT = 0.10
# True resonance: |1 - I_x/I| and |c + k| t_b both below this (dimensionless) -> SpinoptError.
RESONANCE_TOLERANCE = 1e-3
# Samples of the closed-form X and Y for the peak body tilt and angle of attack.
PEAK_SAMPLES = 601

# The registry's disturbances the closed form has a term for (``DisturbanceSpec.r110_refusal``
# None): those with a moment, each fitted by an exponential (eqs. 14, 32); the side force and the
# initial rate enter exactly. The others are refused (``check_supported``).
_SUPPORTED = tuple(d for d in DISTURBANCES if d.r110_refusal is None)
MOMENT_SOURCES = tuple(d.name for d in _SUPPORTED if d.linear.moment is not None)
_PRODUCT_OF_INERTIA = tuple(d.name for d in _SUPPORTED if d.linear.spin_squared)
_SIDE_FORCE = next(d.name for d in _SUPPORTED if d.linear.side_force)
_INITIAL_RATE = next(d.name for d in _SUPPORTED if d.linear.initial_rate)
N_DIST = len(DISTURBANCE_NAMES)


@dataclass(frozen=True)
class R110Fit:
    """R-110's constants for a vehicle, SI (rad, s, m), and the options that made them.

    ``moments[name]`` is the fit ``M0 e^{k t}`` of M/I per unit disturbance (eq. 14; for the
    principal-axis misalignment also per unit p0^2, eq. 32, signed: negative for a prolate body).
    ``normalised_c1 = C1bar e^{-kbar}`` is the constant actually used (see the module notes).
    With ``spin_rate`` given, ``n`` (eq. 13) and the per-source ``C1, C2`` (eq. 17, per unit
    disturbance at azimuth 0) and ``A, B`` (eq. 20a, b) and, for a unit initial rate, ``D, E``
    (eq. 20c, d) are filled in.
    """

    fit: str
    inertia_ratio_option: str
    burn_time: float
    inertia_ratio: float  # I_x/I used (eq. 13)
    damping: float  # c = c'/I used [1/s]
    k1: float  # eq. 23 [1/s]
    k2: float  # [1/s]
    kbar: float  # k1/k2 (inf for k2 = 0)
    C1bar: float  # eq. 24
    C2bar: float  # [1/s]
    normalised_c1: float
    moments: dict  # name -> ExponentialFit
    thrust_over_momentum: ExponentialFit  # T/(mV), eq. 23
    weight: ExponentialFit  # eq. 24 (normalised)
    velocity_ratio: tuple  # (exact V_b/V0, fitted exp(kbar (e^{k2 t_b} - 1)))
    inertia_ratio_range: tuple  # (min, max) of I_x/I over the burn
    damping_range: tuple  # (min, max) of c'/I over the burn [1/s]
    spin_rate: float | None = None
    n: float | None = None
    constants: dict = field(default_factory=dict)  # eq. 17, 20 constants at spin_rate

    def as_dict(self) -> dict:
        """Flat float-valued summary (for result ``info``)."""
        out = {"fit": self.fit, "inertia_ratio_option": self.inertia_ratio_option,
               "inertia_ratio": self.inertia_ratio, "damping": self.damping, "k1": self.k1,
               "k2": self.k2, "kbar": self.kbar, "C1bar": self.C1bar, "C2bar": self.C2bar}
        for name, f in self.moments.items():
            out[f"M0_{name}"] = f.value0
            out[f"k_{name}"] = f.rate
        if self.n is not None:
            out["n"] = self.n
        for key, val in self.constants.items():
            out[key] = val
        return out


# ------------------------------------------------------------------------------------------------
# Fits
# ------------------------------------------------------------------------------------------------
def _speed(vehicle: Vehicle, t: np.ndarray) -> np.ndarray:
    """V(t) = V0 + int_0^t T/m (vacuum, no gravity) on increasing ``t`` starting at 0 [m/s]."""
    x, wq = np.polynomial.legendre.leggauss(8)
    a, b = t[:-1], t[1:]
    tq = 0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * x[None, :]
    acc = vehicle.thrust.sample(tq) / vehicle.mass.sample(tq)
    inc = 0.5 * (b - a) * (acc @ wq)
    return vehicle.initial_speed + np.concatenate([[0.0], np.cumsum(inc)])


def fit_constants(vehicle: Vehicle, spin_rate: float | None = None, *, fit: str = "least_squares",
        inertia_ratio: str = "ignition") -> R110Fit:
    """R-110's fitted constants for ``vehicle`` (eqs. 13, 14, 23, 24, 32).

    ``fit``: ``least_squares`` (in log space over the burn) or ``ignition`` (value and log-slope at
    t = 0). ``inertia_ratio``: ``ignition`` or ``mean`` for the constant I_x/I and c. With
    ``spin_rate`` [rad/s] the spin-dependent constants (n, C1, C2, A, B, D, E) are filled in.
    Raises SpinoptError at true resonance.
    """
    check_choice(fit, FIT_METHODS, "fit")
    check_choice(inertia_ratio, INERTIA_RATIO_OPTIONS, "inertia_ratio")
    check_vehicle(vehicle)
    tb = float(vehicle.burn_time)
    t = np.linspace(0.0, tb, FIT_SAMPLES)
    ix, it = vehicle.roll_inertia.sample(t), vehicle.transverse_inertia.sample(t)
    ratio = ix / it
    cdamp = vehicle.sample_damping_coefficient(t) / it
    if inertia_ratio == "ignition":
        rho, c = float(ratio[0]), float(cdamp[0])  # eq. 13, c after eq. 10
    else:
        rho, c = float(trapezoid(ratio, t) / tb), float(trapezoid(cdamp, t) / tb)

    # eq. 14 and eq. 32: M/I per unit disturbance, one fit per source
    d_ix0 = float(vehicle.roll_inertia.initial - vehicle.transverse_inertia.initial)
    moments = {}
    for name in MOMENT_SOURCES:
        fn = _moment_profile(vehicle, name, d_ix0)
        slope0 = _log_slope_at_ignition(fn, tb) if fit == "ignition" else None
        f = _exp_fit(t, fn(t), fit, slope0)
        if name in _PRODUCT_OF_INERTIA and d_ix0 == 0:
            f = ExponentialFit(0.0, f.rate, f.max_relative_error)  # I_x = I: no moment (eq. 32)
        moments[name] = f

    # eq. 23: T/(mV) = k1 e^{k2 t}
    speed = _speed(vehicle, t)
    a = vehicle.thrust.sample(t) / (vehicle.mass.sample(t) * speed)
    if fit == "ignition":
        # d ln a/dt = T'/T - m'/m - a at t = 0+
        slope0 = (vehicle.thrust.sample_rate(np.array([0.0]))[0] / vehicle.thrust.initial
                  - vehicle.mass.sample_rate(np.array([0.0]))[0] / vehicle.mass.initial - a[0])
        afit = _exp_fit(t, a, "ignition", float(slope0))
    else:
        afit = _exp_fit(t, a, "least_squares")
    k1, k2 = afit.value0, afit.rate
    kbar = k1 / k2 if k2 != 0 else math.inf

    # eq. 24, normalised: e^{k2 s} e^{kbar (e^{k2 s} - 1)} ~ C1 e^{C2bar s}; C1bar = C1 e^{kbar}
    log_weight = k2 * t + k1 * t * exprel(k2 * t)
    if fit == "ignition":
        c1n, c2 = 1.0, k1 + k2
    else:
        c2, lc1 = np.polyfit(t, log_weight, 1)
        c1n, c2 = float(np.exp(lc1)), float(c2)
    wfit_err = float(np.max(np.abs(np.exp(np.log(c1n) + c2 * t - log_weight) - 1.0)))
    weight = ExponentialFit(c1n, c2, wfit_err)
    c1bar = c1n * math.exp(kbar) if kbar < 700 else math.inf

    fitted_ratio = math.exp(k1 * tb * float(exprel(k2 * tb)))
    out = R110Fit(
        fit=fit, inertia_ratio_option=inertia_ratio, burn_time=tb, inertia_ratio=rho, damping=c,
        k1=k1, k2=k2, kbar=kbar, C1bar=c1bar, C2bar=c2, normalised_c1=c1n, moments=moments,
        thrust_over_momentum=afit, weight=weight,
        velocity_ratio=(float(speed[-1] / speed[0]), fitted_ratio),
        inertia_ratio_range=(float(ratio.min()), float(ratio.max())),
        damping_range=(float(cdamp.min()), float(cdamp.max())),
    )
    check_resonance(out)
    if spin_rate is not None:
        out = _with_spin(out, float(spin_rate))
    return out


def _moment_profile(vehicle: Vehicle, name: str, d_ix0: float):
    """``M/I`` per unit of source ``name`` as a function of time (the registry's linear moment
    profile), a product of inertia's per unit epsilon: ``(I_x(0) - I(0)) / I`` (eq. 32)."""
    if name in _PRODUCT_OF_INERTIA:
        return lambda s: (d_ix0 if d_ix0 != 0 else 1.0) / vehicle.transverse_inertia.sample(s)
    moment = DISTURBANCE_BY_NAME[name].linear.moment
    return lambda s: moment(vehicle, s)


def check_supported(magnitudes: dict, where: str = "disturbances") -> None:
    """SpinoptError naming the first disturbance in ``magnitudes`` (name -> SI magnitude) that is
    not zero and that the closed form has no term for (``DisturbanceSpec.r110_refusal``), with the
    reason and the fix."""
    for d in DISTURBANCES:
        if d.r110_refusal is not None and magnitudes.get(d.name, 0.0) != 0.0:
            raise SpinoptError(f"model r110 cannot take the {d.label}: {d.r110_refusal}; use model "
                               "linear or sixdof, or remove it", argument=f"{where}.{d.name}")


def check_resonance(f: R110Fit, sources=MOMENT_SOURCES) -> None:
    """SpinoptError when R-110's closed form is resonant at every spin (eq. 17 denominators).

    ``(c + k)^2 + (p0 - n)^2 = (c + k)^2 + p0^2 (1 - I_x/I)^2`` vanishes for every p0 when
    I_x/I = 1 and c + k = 0: the moment then acts at the nutation frequency, the response grows
    without bound and small angles fail.
    """
    if abs(1.0 - f.inertia_ratio) >= RESONANCE_TOLERANCE:
        return
    for name in sources:
        m = f.moments[name]
        if m.value0 != 0 and abs(f.damping + m.rate) * f.burn_time < RESONANCE_TOLERANCE:
            raise SpinoptError(
                f"R-110 closed form is resonant: I_x/I = {f.inertia_ratio:.6g} (within "
                f"{RESONANCE_TOLERANCE:g} of 1) and c + k = {f.damping + m.rate:.3g} 1/s for the "
                f"{name.replace('_', ' ')} moment, so (c + k)^2 + (p0 - n)^2 ~ 0 at every spin "
                "(R-110 eq. 17); spin cannot average this moment. Use model linear or sixdof, "
                "or check the inertias")


def _with_spin(f: R110Fit, p0: float) -> R110Fit:
    """Fill in n (eq. 13), C1, C2 (eq. 17), A, B (eq. 20a, b) per source and D, E (eq. 20c, d)."""
    from dataclasses import replace

    n = f.inertia_ratio * p0
    c = f.damping
    consts = {}
    for name in MOMENT_SOURCES:
        m = f.moments[name]
        M0 = m.value0 * (p0 * p0 if name in _PRODUCT_OF_INERTIA else 1.0)
        k = m.rate
        den = (c + k) ** 2 + (p0 - n) ** 2
        C1 = M0 * (p0 - n) / den if den > 0 else math.nan  # eq. 17a
        C2 = M0 * (c + k) / den if den > 0 else math.nan  # eq. 17b
        d2 = k * k + p0 * p0
        consts[f"C1_{name}"] = C1
        consts[f"C2_{name}"] = C2
        consts[f"A_{name}"] = (C2 * k - C1 * p0) / d2 if d2 > 0 else math.nan  # eq. 20a
        consts[f"B_{name}"] = (C2 * p0 + C1 * k) / d2 if d2 > 0 else math.nan  # eq. 20b
    d2 = c * c + n * n
    consts["D_initial_pitch_rate"] = c / d2 if d2 > 0 else math.nan  # eq. 20c, w0 = 1, C = 0
    consts["E_initial_pitch_rate"] = n / d2 if d2 > 0 else math.nan  # eq. 20d
    return replace(f, spin_rate=p0, n=n, constants=consts)


# ------------------------------------------------------------------------------------------------
# The closed form (written once for NumPy complex arrays and CasADi pairs)
# ------------------------------------------------------------------------------------------------
def _prefactor(f: R110Fit, t):
    """k1 C1bar e^{-kbar e^{k2 t}} as k1 C1 e^{-k1 t (e^{k2 t} - 1)/(k2 t)} (eqs. 23, 24)."""
    if isinstance(t, (ca.SX, ca.MX)):
        return f.k1 * f.normalised_c1 * ca.exp(-f.k1 * t * exprel(f.k2 * t))
    t = np.asarray(t, dtype=float)
    return f.k1 * f.normalised_c1 * np.exp(-f.k1 * t * exprel(f.k2 * t))


def closed_form(f: R110Fit, p0, w0, u, m, t, *, attitude: bool = False):
    """R-110's Y(t) (eqs. 25, 26 re-derived), and with ``attitude`` also X(t) and w(t).

    ``p0`` spin [rad/s]; ``w0`` initial rate, ``u`` side force per unit thrust, ``m[name]`` the
    complex moment amplitude ``m_j`` of each source in ``MOMENT_SOURCES`` (``M/I = m_j e^{k_j t}``
    in body axes); all complex (NumPy) or ``Cx`` (CasADi); ``t`` [s] a float, array or symbol.
    """
    lam = -f.damping + 1j * (f.inertia_ratio * p0) if not isinstance(p0, (ca.SX, ca.MX)) else \
        Cx(-f.damping, f.inertia_ratio * p0)  # eq. 13, 15: -c + i n
    c2 = f.C2bar
    spin = (1j * p0) if not isinstance(p0, (ca.SX, ca.MX)) else Cx(0.0, p0)
    kap = {name: spin + f.moments[name].rate for name in MOMENT_SOURCES}  # k_j + i p0
    # Y: nodes 0, C2 t, (C2 + lambda) t, (C2 + kappa_j) t, (C2 + i p0) t  (eqs. 21, 22, 24 -> 25, 26)
    nodes = [0.0, c2 * t, (lam + c2) * t] + [(kap[n] + c2) * t for n in MOMENT_SOURCES] + \
        [(spin + c2) * t]
    dd = ExpDividedDifferences(nodes)
    n_src = len(MOMENT_SOURCES)

    def sub(*idx):
        cnt = [0] * len(nodes)
        for i in idx:
            cnt[i] = 1
        return dd(*cnt)

    t2 = t * t
    integral = (w0 * (-1j)) * sub(0, 1, 2) * t2  # initial rate: -i w0 t^2 exp[0, C2 t, (C2+l) t]
    for j, name in enumerate(MOMENT_SOURCES):
        integral = integral + (m[name] * (-1j)) * sub(0, 1, 2, 3 + j) * (t2 * t)
    integral = integral + u * sub(0, 3 + n_src) * t  # side force: u t exp[0, (C2 + i p0) t]
    Y = integral * _prefactor(f, t)  # eq. 25 (imaginary part), eq. 26 (real part)
    if not attitude:
        return Y
    # eqs. 16 to 20: w and X = -i int w
    da = ExpDividedDifferences([0.0, lam * t] + [kap[n] * t for n in MOMENT_SOURCES])
    X = w0 * da(1, 1, 0, 0, 0) * t
    w = w0 * cexp(lam * t)
    for j, name in enumerate(MOMENT_SOURCES):
        cnt_x = [1, 1, 0, 0, 0]
        cnt_x[2 + j] = 1
        cnt_w = [0, 1, 0, 0, 0]
        cnt_w[2 + j] = 1
        X = X + m[name] * da(*cnt_x) * t2
        w = w + m[name] * da(*cnt_w) * t
    X = X * (-1j)
    return Y, X, w


def _amplitudes_numpy(f: R110Fit, p0: np.ndarray, x: np.ndarray, phi: np.ndarray):
    """w0, u, m_j (complex arrays) from magnitudes/azimuths (..., N_DIST) in DISTURBANCE_NAMES
    order (a refused disturbance's column is not read)."""
    z = x * np.exp(1j * phi)
    idx = {name: i for i, name in enumerate(DISTURBANCE_NAMES)}
    m = {}
    for name in MOMENT_SOURCES:
        scale = p0 * p0 if name in _PRODUCT_OF_INERTIA else 1.0
        m[name] = -1j * f.moments[name].value0 * scale * z[..., idx[name]]
    return z[..., idx[_INITIAL_RATE]], z[..., idx[_SIDE_FORCE]], m


# ------------------------------------------------------------------------------------------------
# Public API
# ------------------------------------------------------------------------------------------------
def gains(vehicle: Vehicle, spin_rates, *, fit: str = "least_squares",
          inertia_ratio: str = "ignition", fitted: R110Fit | None = None) -> np.ndarray:
    """Per-disturbance complex gains of the closed form, (n, N_DIST) in DISTURBANCE_NAMES order.

    ``Y(t_b) = sum_i G_i x_i e^{i phi_i}`` exactly (R-110 notes the linearity after eq. 32). A
    disturbance the closed form has no term for gets gain 0 (``check_supported`` refuses it where
    its magnitude is known).
    """
    f = fitted if fitted is not None else fit_constants(vehicle, fit=fit, inertia_ratio=inertia_ratio)
    p = check_spin_rates(spin_rates)
    eye = np.eye(N_DIST)
    out = np.empty((len(p), N_DIST), dtype=complex)
    for i in range(N_DIST):
        w0, u, m = _amplitudes_numpy(f, p, np.broadcast_to(eye[i], (len(p), N_DIST)),
                                     np.zeros((len(p), N_DIST)))
        out[:, i] = closed_form(f, p, w0, u, m, f.burn_time)
    return out


def unit_peak_tilts(spin_rates, fitted: R110Fit) -> np.ndarray:
    """Each disturbance's peak body tilt ``max_t |X_i(t)|`` at unit magnitude, (n, 4) [rad per SI
    unit], at ``PEAK_SAMPLES`` times as ``sweep_r110``'s: the validity of R-110's own motion."""
    p = check_spin_rates(spin_rates)
    t = np.linspace(0.0, fitted.burn_time, PEAK_SAMPLES)[None, :]
    n_dist = len(DISTURBANCE_NAMES)
    out = np.empty((len(p), n_dist))
    for k in range(0, len(p), 64):  # chunks keep the (n, samples) arrays small
        pp = p[k:k + 64, None]
        for i in range(n_dist):
            w0, u, m = _amplitudes_numpy(fitted, pp, np.eye(n_dist)[i], np.zeros(n_dist))
            out[k:k + 64, i] = np.abs(closed_form(fitted, pp, w0, u, m, t, attitude=True)[1]).max(axis=1)
    return out


def stack_fits(fits) -> R110Fit:
    """One fit per sample as one fit whose constants are arrays over the samples: ``gains`` of it at
    the samples' spins (one each) is every sample's closed form at once (elementwise in them)."""
    from dataclasses import replace

    def stacked(fn):
        return ExponentialFit(np.array([fn(f).value0 for f in fits]), np.array([fn(f).rate for f in fits]),
                              max(fn(f).max_relative_error for f in fits))

    scalars = ("burn_time", "inertia_ratio", "damping", "k1", "k2", "kbar", "C1bar", "C2bar", "normalised_c1")
    return replace(fits[0], **{k: np.array([getattr(f, k) for f in fits]) for k in scalars},
                   moments={n: stacked(lambda f, n=n: f.moments[n]) for n in MOMENT_SOURCES},
                   thrust_over_momentum=stacked(lambda f: f.thrust_over_momentum),
                   weight=stacked(lambda f: f.weight))


def sigma_batch(vehicle: Vehicle, params, *, fit: str = "least_squares",
                inertia_ratio: str = "ignition", fitted: R110Fit | None = None) -> np.ndarray:
    """sigma at burnout [rad] for many parameter vectors (n, 9) in PARAM_NAMES order, vectorised.

    The closed form is evaluated once per distinct spin rate (gains), then combined linearly.
    """
    f = fitted if fitted is not None else fit_constants(vehicle, fit=fit, inertia_ratio=inertia_ratio)
    P = np.atleast_2d(np.asarray(params, dtype=float))
    if P.shape[-1] != len(PARAM_NAMES):
        raise SpinoptError(f"params must have {len(PARAM_NAMES)} columns ({', '.join(PARAM_NAMES)}); "
                           f"got shape {P.shape}")
    check_supported({n: float(np.max(np.abs(P[:, PARAM_INDEX[n]]))) for n in DISTURBANCE_NAMES}, "params")
    spins, inverse = np.unique(P[:, PARAM_INDEX["spin_rate"]], return_inverse=True)
    G = gains(vehicle, spins, fitted=f)[inverse]
    x = np.stack([P[:, PARAM_INDEX[n]] for n in DISTURBANCE_NAMES], axis=1)
    phi = np.stack([P[:, PARAM_INDEX[n + "_azimuth"]] for n in DISTURBANCE_NAMES], axis=1)
    return np.abs(np.sum(G * x * np.exp(1j * phi), axis=1))


def sigma_function(vehicle: Vehicle, *, fit: str = "least_squares",
                   inertia_ratio: str = "ignition") -> ca.Function:
    """CasADi Function ``r110_sigma(params (9,)) -> sigma`` [rad] at burnout (eqs. 25 to 27).

    ``params`` in PARAM_NAMES order [SI]; differentiable in every entry (derivative 0 at exactly
    zero disturbance). The fitted constants are numbers baked into the function.
    """
    f = fit_constants(vehicle, fit=fit, inertia_ratio=inertia_ratio)
    params = ca.SX.sym("params", len(PARAM_NAMES))
    Y = _symbolic_y(f, params)
    return ca.Function("r110_sigma", [params], [cabs(Y)], ["params"], ["sigma"])


def gains_function(vehicle: Vehicle, *, fit: str = "least_squares",
                   inertia_ratio: str = "ignition") -> ca.Function:
    """CasADi Function ``r110_gains(spin_rate) -> gains (8,)`` in ``linear.GAIN_NAMES`` order."""
    f = fit_constants(vehicle, fit=fit, inertia_ratio=inertia_ratio)
    p0 = ca.SX.sym("spin_rate")
    parts = []
    for i, name in enumerate(DISTURBANCE_NAMES):
        params = [0.0] * len(PARAM_NAMES)
        params[PARAM_INDEX["spin_rate"]] = p0
        params[PARAM_INDEX[name]] = 1.0
        Y = _symbolic_y(f, ca.vertcat(*params))
        parts += [Y.re, Y.im]
    return ca.Function("r110_gains", [p0], [ca.vertcat(*parts)], ["spin_rate"], ["gains"])


def _symbolic_y(f: R110Fit, params) -> Cx:
    P = {name: params[i] for i, name in enumerate(PARAM_NAMES)}
    p0 = P["spin_rate"]
    z = {n: Cx.polar(P[n], P[n + "_azimuth"]) for n in DISTURBANCE_NAMES}
    m = {}
    for name in MOMENT_SOURCES:
        scale = p0 * p0 if name in _PRODUCT_OF_INERTIA else 1.0
        m[name] = z[name] * Cx(0.0, -f.moments[name].value0) * scale
    return closed_form(f, p0, z[_INITIAL_RATE], z[_SIDE_FORCE], m, f.burn_time)


# ------------------------------------------------------------------------------------------------
# Validity
# ------------------------------------------------------------------------------------------------
def fit_warnings(f: R110Fit, sources=MOMENT_SOURCES) -> list[str]:
    """Warnings when R-110's approximations (eqs. 13, 14, 23, 24) are poor for this vehicle."""
    out = []
    lo, hi = f.inertia_ratio_range
    variation = (hi - lo) / f.inertia_ratio
    if variation > INERTIA_RATIO_VARIATION_LIMIT:
        out.append(f"r110: I_x/I varies from {lo:.3g} to {hi:.3g} over the burn ({100 * variation:.0f} % "
                   f"of the {f.inertia_ratio:.3g} used, limit {100 * INERTIA_RATIO_VARIATION_LIMIT:.0f} %): "
                   "R-110's constant-ratio closed form is then only order-of-magnitude right; use "
                   "model linear")
    clo, chi = f.damping_range
    if chi > 0 and (chi - clo) > DAMPING_VARIATION_LIMIT * max(abs(f.damping), 1e-300):
        out.append(f"r110: jet damping c = c'/I varies from {clo:.3g} to {chi:.3g} 1/s over the burn; "
                   f"R-110 takes it constant ({f.damping:.3g} 1/s, {f.inertia_ratio_option})")
    fits = [("T/(mV) (eq. 23)", f.thrust_over_momentum), ("eq. 24", f.weight)]
    fits += [(f"M/I of the {n.replace('_', ' ')} (eq. 14)", f.moments[n]) for n in sources
             if f.moments[n].value0 != 0]
    for label, e in fits:
        if e.max_relative_error > FIT_ERROR_LIMIT:
            out.append(f"r110: the exponential fit of {label} is off by up to "
                       f"{100 * e.max_relative_error:.0f} % over the burn ({f.fit}); the closed form "
                       "inherits it")
    exact, fitted = f.velocity_ratio
    if abs(math.log(fitted / exact)) > 0.01:
        out.append(f"r110: the fitted T/(mV) gives a velocity ratio V_b/V0 of {fitted:.4g} instead of "
                   f"{exact:.4g}")
    return out


def _active_sources(disturbances: Disturbances):
    check_supported({n: getattr(disturbances, n).value for n in DISTURBANCE_NAMES})
    return tuple(n for n in MOMENT_SOURCES if getattr(disturbances, n).value != 0)


def _histories(f: R110Fit, p: np.ndarray, disturbances: Disturbances, t: np.ndarray):
    """Closed-form Y, X, w on times ``t`` (m,) for spins ``p`` (n,): arrays (n, m)."""
    x = np.array([getattr(disturbances, n).value for n in DISTURBANCE_NAMES])
    phi = np.array([getattr(disturbances, n).azimuth for n in DISTURBANCE_NAMES])
    pp = p[:, None]
    w0, u, m = _amplitudes_numpy(f, pp, x, phi)
    return closed_form(f, pp, w0, u, m, t[None, :], attitude=True)


def simulate_r110(vehicle: Vehicle, disturbances: Disturbances, spin_rate: float, *,
                  gravity=(0.0, 0.0, 0.0), n_points: int | None = None, fit: str = "least_squares",
                  inertia_ratio: str = "ignition") -> ModelRun:
    """One burn with R-110's closed form: the same result layout as ``linear.simulate_linear``.

    Returns a ``ModelRun`` with ``outputs`` (``time``, ``sigma``, ``gamma`` = Im Y, ``lambda`` =
    Re Y, ``pitch`` = -Im X, ``yaw`` = Re X, ``body_tilt``, ``angle_of_attack``,
    ``transverse_rate``, ``spin``, ``speed``: SI, angles in rad), ``directions`` (``X``, ``Y``,
    ``w``), ``warnings`` and ``info.fit`` (the ``R110Fit``: options and fitted constants).
    ``speed`` is the fitted one, ``V0 exp(kbar (e^{k2 t} - 1))``; with ``gravity`` [m/s^2] sigma is
    measured from the undisturbed velocity (``models.reference``).
    """
    p0 = float(check_spin_rates([spin_rate])[0])
    f = fit_constants(vehicle, p0, fit=fit, inertia_ratio=inertia_ratio)
    check_resonance(f, _active_sources(disturbances))
    n_points, notes = history_points(p0, f.burn_time, n_points)
    t = np.linspace(0.0, f.burn_time, int(n_points))
    Y, X, w = (a[0] for a in _histories(f, np.array([p0]), disturbances, t))
    sigma, tilt, aoa = np.abs(Y), np.abs(X), np.abs(X - Y)
    speed = vehicle.initial_speed * np.exp(f.k1 * t * exprel(f.k2 * t))
    outputs = {
        "time": t, "sigma": sigma, "gamma": Y.imag, "lambda": Y.real, "pitch": -X.imag,
        "yaw": X.real, "body_tilt": tilt, "angle_of_attack": aoa, "transverse_rate": np.abs(w),
        "spin": np.full_like(t, p0), "speed": speed,
    }
    outputs, sigma_final = apply_to_surrogate(vehicle, gravity, outputs, Y)
    warnings = notes + fit_warnings(f, _active_sources(disturbances)) + point_warnings(
        vehicle, p0, peak_body_tilt=float(tilt.max()), peak_angle_of_attack=float(aoa.max()),
        sigma=sigma_final, model="r110")
    return ModelRun("r110", p0, outputs, sigma_final, tuple(warnings), RunInfo(fit=f),
                    {"X": X, "Y": Y, "w": w})


def sweep_r110(vehicle: Vehicle, disturbances: Disturbances, spin_rates, *,
               gravity=(0.0, 0.0, 0.0), fit: str = "least_squares",
               inertia_ratio: str = "ignition") -> ModelSweep:
    """sigma at burnout for many spin rates [rad/s], vectorised.

    Returns a ``ModelSweep``: ``sigma`` (n,) [rad], ``gains`` (n, 4) complex, ``peak_body_tilt``
    and ``peak_angle_of_attack`` (n,) [rad] (closed form sampled at ``PEAK_SAMPLES`` times),
    ``warnings`` (one per kind, naming the spin rates affected) and ``info.fit`` (fitted constants).
    """
    p = check_spin_rates(spin_rates)
    f = fit_constants(vehicle, fit=fit, inertia_ratio=inertia_ratio)
    sources = _active_sources(disturbances)
    check_resonance(f, sources)
    G = gains(vehicle, p, fitted=f)
    sigma = surrogate_sigma(vehicle, gravity, vehicle.burn_time, G @ disturbances.amplitudes())
    t = np.linspace(0.0, f.burn_time, PEAK_SAMPLES)
    tilt = np.empty(len(p))
    aoa = np.empty(len(p))
    for k in range(0, len(p), 64):  # chunks keep the (n, samples) arrays small
        Y, X, _ = _histories(f, p[k:k + 64], disturbances, t)
        tilt[k:k + 64] = np.abs(X).max(axis=1)
        aoa[k:k + 64] = np.abs(X - Y).max(axis=1)
    warnings = sweep_warnings(vehicle, p, {"peak body tilt": tilt, "peak angle of attack": aoa,
                                           "sigma": sigma}, "r110")
    warnings = fit_warnings(f, sources) + warnings
    return ModelSweep("r110", p, sigma, tuple(warnings), tilt, aoa, G, RunInfo(fit=f))
