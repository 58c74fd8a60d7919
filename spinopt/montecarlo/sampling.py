"""Reproducible Monte Carlo samples: sample ``i`` is the same however the run is cut up.

The scheme (``SCHEME``, recorded in every manifest):

- One counter-based generator, ``numpy.random.Philox`` (4x64, ten rounds), keyed by
  ``SeedSequence(seed).generate_state(2, uint64)``. Philox turns a 256-bit counter into four
  64-bit words; sample ``i`` owns the counters ``4 i + 1 .. 4 i + 4``, so its 16 words do not
  depend on any other sample.
- A chunk ``[a, b)`` is drawn by one Philox built at counter ``4 a`` (a fresh generator has an
  empty buffer, so its first word is sample ``a``'s first) and ``Generator.random((b - a, 16))``,
  one 64-bit word per double: ``u = k 2^-53`` with ``k`` the word's top 53 bits, and the one value
  0 moved to ``2^-54`` so every inverse CDF is finite.
- Column ``j`` of that row is always input ``COLUMNS[j]``, dispersed or not, so dispersing one
  more input never changes the others' draws (common random numbers across problem variants), and
  each uniform becomes its input by the inverse CDF of its distribution
  (``spinopt.dispersions.Distribution.ppf``), vectorised over the chunk.
- Those 16 columns (``BLOCK0_COLUMNS``) are the scheme's first layout: the first
  ``BLOCK0_DISTURBANCES`` disturbances of the registry, the spin and the vehicle scales. A
  disturbance added to the registry later draws its magnitude and azimuth from a block of its own:
  a Philox keyed by ``SeedSequence([seed, block])``, sample ``i`` owning its counter ``i + 1`` (the
  first two of the four words), so a new disturbance shifts no existing input's numbers.

Measured on this project's 2-core machine (``bench/bench_montecarlo.py``): drawing and converting
a million samples of ``problems/scout_monte_carlo.yaml`` takes about 0.6 s; a
``SeedSequence(seed, spawn_key=(i,))`` and a Generator per sample, the textbook alternative,
costs about 18 us a sample (18 s for a million, 29 times as long).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..dispersions import Dispersions
from ..problem import MAX_MISALIGNMENT, SMALL_ANGLE_DISTURBANCES, Problem
from ..vehicle import DISTURBANCE_NAMES, PARAM_INDEX, PARAM_NAMES, SCALE_NAMES, Vehicle

SCHEME = "philox4x64-counter-blocks-v1"
# The uniform each input draws from, by column; the layout is part of SCHEME (module notes).
BLOCK0_DISTURBANCES = 4
BLOCK0_COLUMNS = tuple(c for n in DISTURBANCE_NAMES[:BLOCK0_DISTURBANCES] for c in (n, f"{n}_azimuth")) \
    + ("spin_rate",) + SCALE_NAMES
LATER_DISTURBANCES = DISTURBANCE_NAMES[BLOCK0_DISTURBANCES:]  # a block each, 1, 2, ...
COLUMNS = BLOCK0_COLUMNS + tuple(c for n in LATER_DISTURBANCES for c in (n, f"{n}_azimuth"))
N_COLUMNS = len(COLUMNS)
COLUMN_INDEX = {name: j for j, name in enumerate(COLUMNS)}
WORDS_PER_COUNTER = 4  # Philox4x64
COUNTERS_PER_SAMPLE = len(BLOCK0_COLUMNS) // WORDS_PER_COUNTER  # in block 0
SMALLEST_UNIFORM = 2.0**-54  # replaces an exact 0 (probability 2^-53)
N_DIST = len(DISTURBANCE_NAMES)
SMALL_ANGLE = SMALL_ANGLE_DISTURBANCES  # the registry's small-angle disturbances

# Per-sample status and the reasons recorded with it (a sample is never dropped silently).
OK, REJECTED, FAILED = 0, 1, 2
STATUS_NAMES = ("ok", "rejected", "failed")
# The reason codes of the ``reason`` column (stored in every Parquet chunk: the numbers are part of
# the store's format). 1 to 5 reject a sample before it runs (``screen``), 6 to 8 mark a run failed.
REASON_OK = 0
REASON_SMALL_ANGLE = 1
REASON_NEGATIVE_MAGNITUDE = 2
REASON_BAD_FACTOR = 3
REASON_ROLL_INERTIA = 4
REASON_INERTIA_TENSOR = 5
REASON_NON_FINITE = 6
REASON_RAISED = 7
REASON_TOO_MANY_STEPS = 8
REASONS = {
    REASON_OK: "ok",
    REASON_SMALL_ANGLE: "a misalignment at or beyond the small-angle limit of 10 deg",
    REASON_NEGATIVE_MAGNITUDE: "a negative disturbance magnitude",
    REASON_BAD_FACTOR: "a spin-rate or vehicle scale factor that is not positive (or not finite)",
    REASON_ROLL_INERTIA: "roll inertia above twice the transverse inertia somewhere in the burn (I_x > 2 I)",
    REASON_INERTIA_TENSOR: "an impossible inertia tensor with the sample's principal-axis misalignment",
    REASON_NON_FINITE: "the burn produced non-finite values",
    REASON_RAISED: "the model raised an error (the message is in the warnings)",
    REASON_TOO_MANY_STEPS: "the burn needs more steps than a 6-DOF run may take (models.sixdof.MAX_STEPS)",
}
REJECTED_REASONS = (REASON_SMALL_ANGLE, REASON_NEGATIVE_MAGNITUDE, REASON_BAD_FACTOR,
                    REASON_ROLL_INERTIA, REASON_INERTIA_TENSOR)
FAILED_REASONS = (REASON_NON_FINITE, REASON_RAISED, REASON_TOO_MANY_STEPS)


def philox_key(seed: int) -> np.ndarray:
    """The 128-bit Philox key of a run seed (``SeedSequence(seed)`` mixes the seed's bits)."""
    return np.random.SeedSequence(int(seed)).generate_state(2, np.uint64)


def uniforms(seed: int, start: int, stop: int) -> np.ndarray:
    """Uniforms in (0, 1) of samples ``start .. stop - 1``, shape (stop - start, ``N_COLUMNS``)
    in ``COLUMNS`` order (module notes)."""
    n = int(stop) - int(start)
    u = _block(philox_key(seed), int(start) * COUNTERS_PER_SAMPLE, (n, len(BLOCK0_COLUMNS)))
    if LATER_DISTURBANCES:
        later = [_block(_block_key(seed, b + 1), int(start), (n, WORDS_PER_COUNTER))[:, :2]
                 for b in range(len(LATER_DISTURBANCES))]
        u = np.hstack([u] + later)
    np.maximum(u, SMALLEST_UNIFORM, out=u)
    return u


def _block_key(seed: int, block: int) -> np.ndarray:
    """The Philox key of a later disturbance's block (module notes)."""
    return np.random.SeedSequence([int(seed), int(block)]).generate_state(2, np.uint64)


def _block(key: np.ndarray, counter: int, shape: tuple) -> np.ndarray:
    words = [(counter >> (64 * k)) & 0xFFFF_FFFF_FFFF_FFFF for k in range(4)]
    return np.random.Generator(np.random.Philox(key=key, counter=words)).random(shape)


@dataclass(frozen=True, eq=False)
class Inputs:
    """The drawn inputs of samples ``index`` [SI].

    ``magnitudes`` and ``azimuths`` (n, 4) in ``DISTURBANCE_NAMES`` order [rad, m, rad, rad/s;
    rad]; ``spin_factor`` (n,) multiplies the nominal spin rate; ``scales`` (n, 7) are the vehicle's
    scale factors in ``SCALE_NAMES`` order (1 = nominal).
    """

    index: np.ndarray
    magnitudes: np.ndarray
    azimuths: np.ndarray
    spin_factor: np.ndarray
    scales: np.ndarray

    @property
    def n(self) -> int:
        return len(self.index)

    def spin_rates(self, nominal: float) -> np.ndarray:
        """Each sample's spin rate [rad/s] for a nominal spin ``nominal`` [rad/s]."""
        return float(nominal) * self.spin_factor

    def params(self, nominal_spin: float) -> np.ndarray:
        """Parameter vectors (n, 9) in ``PARAM_NAMES`` order [SI]."""
        out = np.empty((self.n, len(PARAM_NAMES)))
        out[:, PARAM_INDEX["spin_rate"]] = self.spin_rates(nominal_spin)
        for i, name in enumerate(DISTURBANCE_NAMES):
            out[:, PARAM_INDEX[name]] = self.magnitudes[:, i]
            out[:, PARAM_INDEX[name + "_azimuth"]] = self.azimuths[:, i]
        return out

    def amplitudes(self) -> np.ndarray:
        """Complex amplitudes ``x_i e^{i phi_i}`` (n, 4) [SI]."""
        return self.magnitudes * np.exp(1j * self.azimuths)

    def take(self, rows) -> "Inputs":
        return Inputs(self.index[rows], self.magnitudes[rows], self.azimuths[rows],
                      self.spin_factor[rows], self.scales[rows])

    def with_magnitude_factors(self, factors: np.ndarray) -> "Inputs":
        """The same draws with each disturbance's magnitude times ``factors`` (4,)."""
        return Inputs(self.index, self.magnitudes * np.asarray(factors, dtype=float)[None, :],
                      self.azimuths, self.spin_factor, self.scales)

    @property
    def vehicle_is_nominal(self) -> np.ndarray:
        """Rows whose vehicle scales are all exactly 1."""
        return np.all(self.scales == 1.0, axis=1)


class Sampler:
    """Draws the inputs of a problem's dispersions: ``draw(start, stop)`` for a chunk, the same
    numbers however the samples are chunked (module notes); ``from_uniforms`` maps any points of
    the unit hypercube (the Saltelli design of the sensitivity analysis) the same way."""

    def __init__(self, problem: Problem, seed: int):
        if problem.dispersions is None:
            from ..errors import ProblemError

            raise ProblemError("the problem has no dispersions section; add one (problems/README.md)",
                               path=problem.path or "problem", key="dispersions")
        self.dispersions: Dispersions = problem.dispersions
        self.seed = int(seed)
        self.nominal = problem.disturbances

    def draw(self, start: int, stop: int) -> Inputs:
        return self.from_uniforms(uniforms(self.seed, start, stop), np.arange(start, stop, dtype=np.int64))

    def from_uniforms(self, u: np.ndarray, index: np.ndarray | None = None) -> Inputs:
        """Inputs from uniforms (n, ``N_COLUMNS``) in ``COLUMNS`` order; columns of undispersed inputs are
        ignored (those inputs keep their nominal value)."""
        u = np.asarray(u, dtype=float)
        n = len(u)
        mags, azs = np.empty((n, N_DIST)), np.empty((n, N_DIST))
        for i, name in enumerate(DISTURBANCE_NAMES):
            d = self.dispersions.disturbance(name)
            if d is None:
                nominal = getattr(self.nominal, name)
                mags[:, i], azs[:, i] = nominal.value, nominal.azimuth
            else:
                mags[:, i] = d.magnitude.ppf(u[:, COLUMN_INDEX[name]])
                azs[:, i] = d.azimuth.ppf(u[:, COLUMN_INDEX[f"{name}_azimuth"]])
        spin = self._factor("spin_rate", u)
        scales = np.column_stack([self._factor(name, u) for name in SCALE_NAMES])
        index = np.arange(n, dtype=np.int64) if index is None else np.asarray(index, dtype=np.int64)
        return Inputs(index, mags, azs, spin, scales)

    def _factor(self, name: str, u: np.ndarray) -> np.ndarray:
        dist = self.dispersions.factor(name)
        if dist is None:
            return np.ones(len(u))
        return dist.ppf(u[:, COLUMN_INDEX[name]])

    def dispersed_columns(self) -> dict[str, tuple[int, ...]]:
        """Input groups of the sensitivity analysis: each dispersed disturbance (magnitude and
        azimuth together) and each dispersed factor, with their uniform columns."""
        out = {}
        for name in self.dispersions.names:
            if name in DISTURBANCE_NAMES:
                out[name] = (COLUMN_INDEX[name], COLUMN_INDEX[f"{name}_azimuth"])
            else:
                out[name] = (COLUMN_INDEX[name],)
        return out


# ----------------------------------------------------------------------------------------------
# Physical screening: samples outside the model are rejected, with their reason, before any run


def _inertia_segments(vehicle: Vehicle):
    """Roll and transverse inertia at the burn's inertia breakpoints, divided by the largest
    inertia (their products near 1e308 would overflow), and the segment lengths [s]."""
    tb = vehicle.burn_time
    times = sorted({0.0, tb, *(t for p in (vehicle.roll_inertia, vehicle.transverse_inertia)
                               for t in p.times if 0.0 < t < tb)})
    grid = np.array(times)
    scale = max(max(abs(v) for v in vehicle.roll_inertia.values),
                max(abs(v) for v in vehicle.transverse_inertia.values)) or 1.0
    return grid, vehicle.roll_inertia.sample(grid) / scale, vehicle.transverse_inertia.sample(grid) / scale


def screen(vehicle: Vehicle, inputs: Inputs) -> np.ndarray:
    """The rejection reason of each sample (``REASONS``; ``REASON_OK`` = may be run) [int8, (n,)].

    The inertia rules are those of the problem file, applied to each sample's scaled vehicle
    exactly: ``I_x <= 2 I`` at the breakpoints (it is linear between them), and the tensor with
    ``J_xe = (s_x I_x(0) - s_t I(0)) tan(2 epsilon) / 2`` physical, ``4 J_xe^2 <= min_t s_x I_x
    (2 s_t I - s_x I_x)``, whose minimum over each segment is at an end or at the vertex of the
    quadratic (``spinopt.vehicle.inertia_is_physical`` for one vehicle).
    """
    n = inputs.n
    reason = np.zeros(n, dtype=np.int8)
    x = inputs.magnitudes
    factors = np.column_stack([inputs.spin_factor, inputs.scales])
    bad_factor = ~np.all(np.isfinite(factors) & (factors > 0), axis=1)
    # a spin factor of exactly 0 is a non-spinning stage, which the models handle
    bad_factor &= ~((inputs.spin_factor == 0) & np.all(np.isfinite(inputs.scales) & (inputs.scales > 0), axis=1))
    negative = np.any(x < 0, axis=1) | ~np.all(np.isfinite(x), axis=1)
    small = np.column_stack([x[:, DISTURBANCE_NAMES.index(name)] for name in SMALL_ANGLE])
    too_large = np.any(small >= MAX_MISALIGNMENT, axis=1)
    sx = inputs.scales[:, SCALE_NAMES.index("roll_inertia")]
    st = inputs.scales[:, SCALE_NAMES.index("transverse_inertia")]
    eps = x[:, DISTURBANCE_NAMES.index("principal_axis_misalignment")]
    with np.errstate(all="ignore"):
        r = st / sx  # ratios of the scales: the rules hold up to the common factor sx^2
        if np.all(r == r[0]):  # one inertia ratio for every sample (nominal): one margin
            margin, triangle = _tensor_margin(vehicle, r[:1])
            margin, triangle = np.full(n, margin[0]), np.full(n, triangle[0])
        else:
            margin, triangle = _tensor_margin(vehicle, r)
        grid, ix, it = _inertia_segments(vehicle)
        j = 0.5 * (ix[0] - r * it[0]) * np.tan(2.0 * eps)
        tensor = ~(4.0 * j * j <= margin)
    for code, bad in ((REASON_INERTIA_TENSOR, tensor), (REASON_ROLL_INERTIA, triangle),
                      (REASON_SMALL_ANGLE, too_large), (REASON_NEGATIVE_MAGNITUDE, negative),
                      (REASON_BAD_FACTOR, bad_factor)):
        reason[bad] = code  # the last assignment wins: the most basic reason is reported
    return reason


def _tensor_margin(vehicle: Vehicle, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``min_t I_x (2 r I - I_x)`` over the burn (exact, per segment at the ends or the vertex of
    the quadratic) and whether ``2 r I - I_x < 0`` somewhere, for inertia-scale ratios ``r``
    (n,) = s_t / s_x, in units of the largest inertia squared."""
    grid, ix, it = _inertia_segments(vehicle)
    r = r[:, None]
    b = 2.0 * r * it[None, :] - ix[None, :]  # (2 I - I_x) / sx at the breakpoints
    triangle = np.any(b < 0, axis=1)
    a0, b0 = ix[None, :-1], b[:, :-1]
    h = np.diff(grid)[None, :]
    a1, b1 = np.diff(ix)[None, :] / h, np.diff(b, axis=1) / h
    tau = -(a0 * b1 + a1 * b0) / (2.0 * a1 * b1)
    inside = (a1 * b1 > 0) & (tau > 0) & (tau < h)
    vertex = np.where(inside, (a0 + a1 * tau) * (b0 + b1 * tau), np.inf)
    return np.minimum(np.min(ix[None, :] * b, axis=1), np.min(vertex, axis=1)), triangle
