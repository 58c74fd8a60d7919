"""Explicit Runge-Kutta methods as Butcher tableaux, and one fixed step of any of them.

The 6-DOF (``models.sixdof``) unrolls these steps symbolically in CasADi and compiles the result,
so a method is only its coefficients: ``A`` (strictly lower triangular, rows as tuples), weights
``b`` and nodes ``c``. Coefficients are exact rationals written as float divisions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class Tableau:
    """An explicit Runge-Kutta method: ``k_i = f(t + c_i h, x + h sum_j a_ij k_j)``,
    ``x(t + h) = x + h sum_i b_i k_i``."""

    name: str
    order: int
    a: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    c: tuple[float, ...]
    source: str
    # Weights of an embedded solution of order ``order - 1`` on the same stages plus, when one
    # longer, the stage ``f(t + h, x(t + h))`` at the step's end (first same as last), or None.
    b_hat: tuple[float, ...] | None = None

    @property
    def stages(self) -> int:
        return len(self.b)


# Kutta (1901): the classical fourth-order method.
RK4 = Tableau(
    "rk4", 4,
    a=((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)),
    b=(1 / 6, 1 / 3, 1 / 3, 1 / 6),
    c=(0.0, 0.5, 0.5, 1.0),
    source="Kutta (1901); Hairer, Norsett and Wanner, Solving ODEs I, table II.1.2",
)

# Dormand and Prince (1980), RK5(4)7M, fifth-order solution. Its seventh stage only serves the
# embedded error estimate (b_7 = 0), so a fixed step costs six evaluations.
DP5 = Tableau(
    "dp5", 5,
    a=(
        (),
        (1 / 5,),
        (3 / 40, 9 / 40),
        (44 / 45, -56 / 15, 32 / 9),
        (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
        (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
    ),
    b=(35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84),
    c=(0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0),
    source="Dormand and Prince, J. Comput. Appl. Math. 6(1), 19-26 (1980), RK5(4)7M; "
           "Hairer, Norsett and Wanner, Solving ODEs I, table II.5.2",
    b_hat=(5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40),
)

TABLEAUX = {t.name: t for t in (RK4, DP5)}


def step(tableau: Tableau, f: Callable, t, x, h, stages: list | None = None):
    """One step of ``tableau`` for ``dx/dt = f(t, x, i)`` (``i`` the stage index), symbolic or numeric.

    ``f`` gets the stage index so a caller can hand each stage precomputed data (the 6-DOF passes
    the frame rotations at the stage time). Zero coefficients are skipped, so the unrolled graph
    holds only the operations the method needs. ``stages``: a list the stage derivatives are
    appended to (for ``embedded_difference``).
    """
    k = []
    for i in range(tableau.stages):
        xi = x
        for j, aij in enumerate(tableau.a[i]):
            if aij != 0.0:
                xi = xi + (aij * h) * k[j]
        k.append(f(t + tableau.c[i] * h, xi, i))
    if stages is not None:
        stages.extend(k)
    increment = 0
    for bi, ki in zip(tableau.b, k):
        if bi != 0.0:
            increment = increment + (bi * h) * ki
    return x + increment


def embedded_difference(tableau: Tableau, stages: list, h, last=None):
    """``x - x_hat`` of one step: the higher-order solution less the embedded one, ``h sum_i
    (b_i - b_hat_i) k_i``, from the step's ``stages`` and, for a first-same-as-last pair, ``last``
    = ``f(t + h, x(t + h))``. The standard estimate of the embedded solution's local error.
    """
    if tableau.b_hat is None:
        raise ValueError(f"{tableau.name} has no embedded solution")
    ks = list(stages)
    if len(tableau.b_hat) > len(tableau.b):
        if last is None:
            raise ValueError(f"{tableau.name}'s embedded solution needs the stage at the step's end")
        ks.append(last)
    out = 0
    for i, (k, bh) in enumerate(zip(ks, tableau.b_hat)):
        d = (tableau.b[i] if i < len(tableau.b) else 0.0) - bh
        if d != 0.0:
            out = out + (d * h) * k
    return out
