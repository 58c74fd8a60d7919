"""Motor data: RASP ``.eng`` thrust curves and quantities that follow the delivered impulse.

``read_eng(path)`` reads a RASP thrust curve (the format of thrust-curve collections and
OpenRocket) into a ``MotorCurve`` [SI]; ``ImpulseGrid`` turns any thrust ``Profile`` into the
piecewise-linear table of a quantity that moves from its ignition to its burnout value in
proportion to the impulse delivered so far (constant specific impulse). ``spinopt.problem`` reads
both forms from problem files (``thrust: {file: ...}``, ``mass: {follows: impulse, ...}``);
``problems/README.md`` documents them key by key and ``docs/conventions.md`` says how they enter
the models.

The RASP format: ``;`` starts a comment (whole lines or the end of a line), blank lines are
skipped; the first other line is the header, seven fields separated by spaces::

    name diameter[mm] length[mm] delays propellant_mass[kg] total_mass[kg] manufacturer

(delays a dash-separated list of seconds, or ``P`` for plugged), then one ``time thrust`` row a
line [s, N], times increasing, usually ending at zero thrust. One motor per file.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ProblemError
from .units import echo, format_number, shorten
from .vehicle import Profile

# Limits on what a motor file may make the reader do (yaml_reader's limits, for .eng files).
# A 1000-row curve is about 20 kB; the comment lines of collection files add a few hundred bytes.
MAX_ENG_BYTES = 200_000
# Rows of a thrust curve: as for tables in problem files (spinopt.problem.MAX_TABLE_ROWS); the
# curves of thrust-curve collections have 10-100 rows, a test-stand record resampled to 1000 rows
# is exact to far below its measurement error.
MAX_ENG_ROWS = 1000
HEADER_FIELDS = ("name", "diameter", "length", "delays", "propellant_mass", "total_mass",
                 "manufacturer")
HEADER_HELP = ("name diameter length delays propellant_mass total_mass manufacturer (diameter and "
               "length in mm, delays such as 6-10-14 or P, masses in kg), e.g. "
               '"X248-EST 457 1500 P 206.8 229.8 spinopt"')
# A given mass change (ignition - burnout) must match the header's propellant mass within this:
# headers round to 3-4 significant figures and inert losses (igniter, nozzle erosion) are a few
# tenths of a percent, while the slips worth catching are large (lbm read as kg: 2.2x; another
# motor's file; the total mass for the propellant mass).
PROPELLANT_MASS_RTOL = 0.01
# Impulse-following tables: interpolation error at most this, relative to the quantity's smallest
# value over the burn. The models' cost grows with the rows (a Profile is a hinge sum, O(rows) per
# evaluation); on problems/scout_motor_file.yaml (bench/bench_motor_tables.py --compile; the
# machine is shared, so read the ratios):
#   rtol   rows   sigma change   linear model run   6-DOF first run (compiles the vehicle)
#   1e-3     25       3.0e-4          0.9 s                 4.9 s
#   1e-4     59       1.8e-5          1.6 s                  11 s
#   1e-5    161       1.6e-6          3.2 s                  54 s
#   1e-6    491       2.7e-7          9.3 s                 147 s
# (the bare 19-row curve: 5.6 s to compile; scout_like.yaml's two-row tables: 2.5 s, linear 0.4 s).
# 1e-5 moves sigma six times less than the 6-DOF's own RK4 error (1e-5 against CVODES), so the
# table is as good as exact for every model; 1e-6 would triple the rows for nothing measurable.
IMPULSE_TABLE_RTOL = 1e-5
# At most this many rows (twice a table's limit: the grid holds every row of the thrust, up to
# MAX_ENG_ROWS, and the steps between them); past it the tolerance is relaxed and a warning says so.
MAX_IMPULSE_TABLE_ROWS = 2 * MAX_ENG_ROWS

_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")  # no nan, inf, 1_000, 0x10
_DELAY = re.compile(r"(?:\d+(?:\.\d*)?|\.\d+|[Pp])")


@dataclass(frozen=True)
class MotorCurve:
    """A RASP thrust curve and its header [SI].

    ``times``/``thrusts`` are the rows as in the file; ``profile`` is the thrust from ignition,
    with ``(0 s, 0 N)`` put in front when the file starts after 0 (RASP curves usually start a few
    hundredths of a second in, with the thrust rising from zero).
    """

    written: str  # the path as the problem file wrote it
    name: str
    diameter: float  # [m]
    length: float  # [m]
    delays: str  # as in the file, e.g. "6-10-14" or "P"
    propellant_mass: float  # [kg]
    total_mass: float  # [kg]
    manufacturer: str
    times: tuple[float, ...]  # [s]
    thrusts: tuple[float, ...]  # [N]

    @property
    def profile(self) -> Profile:
        """The thrust [N] as a ``Profile`` from t = 0."""
        if self.times[0] > 0.0:
            return Profile((0.0,) + self.times, (0.0,) + self.thrusts)
        return Profile(self.times, self.thrusts)

    @property
    def end_time(self) -> float:
        """The last time of the curve [s] (its burnout)."""
        return self.times[-1]

    @property
    def total_impulse(self) -> float:
        """Impulse of the whole curve [N s] (exact for piecewise-linear thrust)."""
        p = self.profile
        return float(cumulative_impulse(p, np.array([self.end_time]))[0])

    def describe(self) -> str:
        return (f"{self.name} ({self.manufacturer}, {len(self.times)} rows, "
                f"{format_number(self.total_impulse / 1e3)} kN*s over {format_number(self.end_time)} s, "
                f"{format_number(self.propellant_mass)} kg propellant)")


class _EngError(Exception):
    def __init__(self, line: int | None, message: str):
        super().__init__(message)
        self.line = line


def read_eng(path, *, written: str | None = None, problem_path: str | None = None,
             key: str | None = None) -> MotorCurve:
    """Read the RASP ``.eng`` thrust curve at ``path`` (format in the module docstring).

    Parameters
    ----------
    path : str or Path
        The motor file.
    written : str, optional
        The path as a problem file wrote it (kept in ``MotorCurve.written``); default ``path``.
    problem_path, key : str, optional
        The problem file and key path that named the motor file, for the messages.

    Returns
    -------
    MotorCurve
        Header and rows in SI (diameter and length in m, masses in kg, times in s, thrust in N).

    Raises
    ------
    ProblemError
        Naming ``problem_path`` and ``key``, then the motor file and its line: a missing or
        non-regular file, more than ``MAX_ENG_BYTES`` bytes or ``MAX_ENG_ROWS`` rows, no header, a
        header without its seven fields or with non-numeric or non-positive sizes and masses (or a
        total mass below the propellant mass), a row that is not two plain numbers, a negative
        time, times not increasing, negative thrust, fewer than two rows, no impulse, a second
        motor in the file, NUL bytes.
    """
    shown = str(path)

    def fail(line, message):
        head = f"motor file {shown}" + (f", line {line}" if line else "")
        raise ProblemError(f"{head}: {message}", path=problem_path, key=key) from None

    p = Path(path)
    try:
        if not p.is_file():
            fail(None, "no such file" + ("" if not p.exists() else " (not a regular file)") +
                 "; the path is relative to the problem file: check its spelling and folder")
        with open(p, "rb") as f:
            data = f.read(MAX_ENG_BYTES + 1)
    except OSError as exc:
        fail(None, f"cannot read it ({exc.strerror or exc})")
    if len(data) > MAX_ENG_BYTES:
        fail(None, f"the file is larger than {MAX_ENG_BYTES // 1000} kB (a thrust curve of "
             f"{MAX_ENG_ROWS} rows is about 20 kB): is this the right file?")
    try:
        return _parse(_decode(data), written if written is not None else shown, len(data))
    except _EngError as exc:
        fail(exc.line, str(exc))


def _decode(data: bytes) -> str:
    if b"\x00" in data:
        raise _EngError(None, "contains NUL bytes: not a text file (or UTF-16); save it as plain "
                        "text (ASCII, UTF-8 or Latin-1)")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")  # OpenRocket reads RASP files as ISO-8859-1


def _number(text: str) -> float | None:
    if not _NUMBER.fullmatch(text):
        return None
    value = float(text)
    return value if math.isfinite(value) else None


def _parse(text: str, written: str, size: int) -> MotorCurve:
    header, rows = None, []
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.split(";", 1)[0].strip()
        if not line:
            continue
        fields = line.split()
        if header is None:
            header = _header(fields, n, size)
            continue
        values = [_number(x) for x in fields]
        if len(fields) != 2 or None in values:
            if len(fields) == 7 and _number(fields[0]) is None:
                raise _EngError(n, "a second header line: spinopt reads one motor a file; keep one "
                                "motor's header and rows (a collection file holds several)")
            # the offending token only: the rest of the line is not the reader's to repeat
            what = (f"has {len(fields)} fields" if len(fields) != 2 else
                    f"{echo(shorten(fields[values.index(None)]))} is not a plain number")
            raise _EngError(n, f"{what}; a row is two plain numbers, time in s and thrust in N "
                            "(such as \"0.5 17250\"): correct it or comment it out with ;")
        t, thrust = values
        if len(rows) >= MAX_ENG_ROWS:
            raise _EngError(n, f"more than {MAX_ENG_ROWS} rows; resample the curve (a few tens of "
                            "rows follow a thrust curve closely)")
        if t < 0:
            raise _EngError(n, f"time {format_number(t)} s is negative; times are from ignition, "
                            "0 s or later")
        if rows and t <= rows[-1][0]:
            raise _EngError(n, f"times must increase, but {format_number(t)} s follows "
                            f"{format_number(rows[-1][0])} s on the row before; sort the rows or "
                            "remove the repeated time")
        if thrust < 0:
            raise _EngError(n, f"thrust {format_number(thrust)} N at {format_number(t)} s is "
                            "negative; give the thrust's magnitude (zero at the end of the burn)")
        rows.append((t, thrust, n))
    if header is None:
        raise _EngError(None, f"holds no motor (only comments or blank lines); a RASP file starts "
                        f"with the header {HEADER_HELP}, then time-thrust rows")
    if len(rows) < 2:
        raise _EngError(None, f"has {len(rows)} data row{'' if len(rows) == 1 else 's'} after the "
                        "header; a thrust curve needs at least two time-thrust rows")
    times = tuple(r[0] for r in rows)
    thrusts = tuple(r[1] for r in rows)
    curve = MotorCurve(written=written, times=times, thrusts=thrusts, **header)
    with np.errstate(all="ignore"):
        impulse = curve.total_impulse
        slopes = np.diff(thrusts) / np.diff(times)
    if not (math.isfinite(impulse) and np.isfinite(slopes).all()):
        raise _EngError(None, "its thrust changes too fast, or its impulse is too large, to compute "
                        "with (a float overflows); check the columns are time in s and thrust in N")
    if impulse <= 0:
        raise _EngError(None, "the thrust is zero on every row: the curve delivers no impulse")
    return curve


# The header's numeric fields (diameter, length, propellant and total mass), by position.
_HEADER_NUMBERS = (1, 2, 4, 5)


def _not_a_motor_file(n: int, size: int, found: str) -> _EngError:
    """The refusal of a file that does not look like a RASP motor file: what was expected and what
    the first line is in outline (how many fields, which are numbers), never its text, so a
    mistyped path (/etc/shadow, /proc/self/maps) echoes nothing of what it names."""
    return _EngError(None, f"not a RASP .eng motor file ({size} bytes): its first line that is not "
                     f"a ; comment, line {n}, {found}; a motor file starts with the header "
                     f"{HEADER_HELP}, then time-thrust rows: check the path names the motor's .eng file")


def _header(fields: list[str], n: int, size: int) -> dict:
    """The header's values, or an error. A first line that is not a header in outline (seven
    fields with at most one of the four sizes and masses not a number; eight or more only where
    the name holds a space) means the file is not a motor file, and nothing of it is quoted; a
    header with one bad field quotes that field only."""
    count = len(fields)
    if count == 2 and all(_number(x) is not None for x in fields):
        raise _EngError(n, "expected the header line, got a row of two numbers: the file has no "
                        f"header; put first {HEADER_HELP}")
    tail = fields[-6:]
    if count > len(HEADER_FIELDS) and sum(_number(tail[i - 1]) is not None for i in _HEADER_NUMBERS) >= 3:
        raise _EngError(n, f"the header has {count} fields, RASP needs {len(HEADER_FIELDS)} (a name "
                        f"with a space counts as two: join it, e.g. X248_EST): {HEADER_HELP}")
    numbers = sum(_number(fields[i]) is not None for i in _HEADER_NUMBERS) if count == 7 else 0
    if count != len(HEADER_FIELDS) or numbers < 3:
        found = (f"has {count} field{'' if count == 1 else 's'} where a RASP header has "
                 f"{len(HEADER_FIELDS)}" if count != len(HEADER_FIELDS) else
                 f"has seven fields but {4 - numbers} of its four sizes and masses are not numbers")
        raise _not_a_motor_file(n, size, found)
    name, diameter, length, delays, propellant, total, manufacturer = fields
    out = {"name": name, "delays": delays, "manufacturer": manufacturer}
    for label, text, scale, unit in (("diameter", diameter, 1e-3, "mm"), ("length", length, 1e-3, "mm"),
                                     ("propellant_mass", propellant, 1.0, "kg"),
                                     ("total_mass", total, 1.0, "kg")):
        value = _number(text)
        if value is None or value <= 0:
            raise _EngError(n, f"the header's {label.replace('_', ' ')} {echo(shorten(text))} is not "
                            f"a positive plain number (in {unit}); the header is {HEADER_HELP}")
        out[label] = value * scale
    if not all(_DELAY.fullmatch(d) for d in delays.split("-")):
        raise _EngError(n, f"the header's delays {echo(shorten(delays))} are not a dash-separated "
                        "list of seconds or P (plugged), such as 6-10-14, 0 or P; the header is "
                        f"{HEADER_HELP}")
    if out["total_mass"] < out["propellant_mass"]:
        raise _EngError(n, f"the header's total mass {format_number(out['total_mass'])} kg is below "
                        f"its propellant mass {format_number(out['propellant_mass'])} kg (the "
                        "loaded motor includes its propellant): are the two columns swapped?")
    return out


# ----------------------------------------------------------------------------------------------
# Quantities that follow the delivered impulse


def cumulative_impulse(thrust: Profile, t) -> np.ndarray:
    """I(t) = int_0^t T [N s] at times ``t`` [s], exact for piecewise-linear thrust (the profile's
    own extension past its last time included)."""
    t = np.asarray(t, dtype=float)
    knots = np.asarray(thrust.times, dtype=float)
    values = np.asarray(thrust.values, dtype=float)
    slopes = np.asarray(thrust.slopes(), dtype=float)
    with np.errstate(all="ignore"):  # overflowing input gives inf, caught by the callers' checks
        at_knots = np.concatenate([[0.0], np.cumsum(0.5 * (values[1:] + values[:-1]) * np.diff(knots))])
        k = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 1)
        if len(slopes) < len(knots):  # the last segment's slope extends past the last knot
            slopes = np.append(slopes, slopes[-1])
        tau = t - knots[k]
        return at_knots[k] + values[k] * tau + 0.5 * slopes[k] * tau * tau


@dataclass(frozen=True)
class ImpulseGrid:
    """Times on which impulse-following quantities are tabulated, and the exact impulse fraction
    there.

    On a segment where thrust is linear with slope ``s``, ``q(t) = q0 + (q1 - q0) I(t) / I_total``
    is a quadratic with ``q'' = (q1 - q0) s / I_total``, and the chord over a step ``h`` is off by
    at most ``|q''| h^2 / 8`` (at the step's midpoint; exact, not a bound, for a quadratic). Each
    thrust segment is cut into ``ceil(L sqrt(sensitivity |s| / (8 rtol I_total)))`` equal steps,
    ``sensitivity`` the largest ``|q1 - q0| / min(q)`` of the quantities sharing the grid, so every
    one of them is within ``rtol`` relative of its exact value. Past ``max_rows`` rows the steps are
    spread in proportion to ``L sqrt(|s|)`` (which equalises the error over segments) and
    ``max_relative_error`` says what was reached.
    """

    times: tuple[float, ...]  # [s], 0 to the burn time, every thrust breakpoint in between
    fraction: tuple[float, ...]  # I(t) / I_total at ``times``, exact
    total_impulse: float  # I_total [N s]
    sensitivity: float  # largest |q1 - q0| / min(q) of the quantities it was built for
    max_relative_error: float  # worst |q - q_table| / min(q) over the burn, for that sensitivity

    @classmethod
    def build(cls, thrust: Profile, burn_time: float, total_impulse: float, sensitivity: float,
              rtol: float = IMPULSE_TABLE_RTOL, max_rows: int = MAX_IMPULSE_TABLE_ROWS) -> "ImpulseGrid":
        """The grid over [0, ``burn_time``] for ``thrust``.

        Parameters
        ----------
        thrust : Profile
            Thrust [N], piecewise linear (it may run past ``burn_time``).
        burn_time : float
            End of the table [s].
        total_impulse : float
            I_total [N s]: the whole curve's impulse (a quantity reaches its burnout value where
            I(t) = I_total).
        sensitivity : float
            The largest ``spinopt.motors.sensitivity(ignition, burnout)`` of the quantities that
            will share the grid.
        rtol : float
            Relative error asked for (of each quantity's smallest value).
        max_rows : int
            Most rows; past it the tolerance is relaxed (``max_relative_error`` says how far).
        """
        knots = np.array(sorted({0.0, float(burn_time)} | {float(t) for t in thrust.times
                                                           if 0.0 < t < burn_time}))
        lengths = np.diff(knots)
        with np.errstate(all="ignore"):
            slopes = np.abs(np.diff(thrust.sample(knots))) / lengths
            # steps per segment for the tolerance; inf or nan (overflow) takes the capped branch
            weight = lengths * np.sqrt(slopes)
            need = weight * np.sqrt(sensitivity / (8.0 * rtol * total_impulse))
            cap = max_rows - 1 - len(lengths)  # room for the ceilings below
            if np.isfinite(need).all() and need.sum() <= cap:
                steps = np.maximum(1, np.ceil(need)).astype(int)
            elif np.isfinite(weight).all() and weight.sum() > 0:
                steps = np.maximum(1, np.ceil(weight / weight.sum() * cap)).astype(int)
            else:  # sizes beyond floats: one step a segment; the reader's checks refuse the values
                steps = np.ones(len(lengths), dtype=int)
            pieces = [knots[:1]] + [a + (b - a) * np.arange(1, n + 1) / n
                                    for a, b, n in zip(knots[:-1], knots[1:], steps)]
            times = np.concatenate(pieces)
            times[-1] = burn_time
            fraction = cumulative_impulse(thrust, times) / total_impulse
            h = lengths / steps
            err = float(np.max(sensitivity * slopes * h * h / (8.0 * total_impulse)))
        return cls(tuple(float(t) for t in times), tuple(float(f) for f in fraction),
                   float(total_impulse), float(sensitivity), err)

    def quantity(self, ignition: float, burnout: float) -> Profile:
        """The table of a quantity that moves from ``ignition`` to ``burnout`` [SI] in proportion to
        the impulse fraction; it reaches ``burnout`` where the fraction reaches 1."""
        f = np.asarray(self.fraction)
        with np.errstate(all="ignore"):  # this form is exact at both ends and cannot overflow
            values = (1.0 - f) * ignition + f * burnout
        return Profile(self.times, tuple(float(v) for v in values))

    def exact(self, ignition: float, burnout: float, thrust: Profile, t) -> np.ndarray:
        """The exact impulse-following value at times ``t`` [s] (the oracle of the table)."""
        f = cumulative_impulse(thrust, t) / self.total_impulse
        return (1.0 - f) * ignition + f * burnout


def sensitivity(ignition: float, burnout: float) -> float:
    """|q1 - q0| / min(|q0|, |q1|): how much a relative error in the impulse fraction is magnified
    in the quantity, relative to its smallest value (inf when a value is 0: refused later)."""
    with np.errstate(all="ignore"):
        low = min(abs(ignition), abs(burnout))
        return float(abs(burnout - ignition) / low) if low > 0 else math.inf
