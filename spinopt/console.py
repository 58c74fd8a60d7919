"""What the command line writes, and the checks of where it will write, made before the work.

Every line the command line prints goes through ``say``, which escapes control characters
(``spinopt.text.printable``): a problem's name, source or notes, a key or a value quoted in a
message, a warning, a path, all of it can come from a file, and none of it may drive the
terminal. ``--json`` output is escaped by ``json.dumps`` itself. The output paths a command takes
(``--plot``, ``--csv``; ``--out`` directories are checked by the functions that write them) are
checked by ``check_output_paths`` before anything runs, and a plot that still fails at the end
(``write_plot``) leaves the printed result in place.
"""

from __future__ import annotations

import json
import math
import sys

from .errors import SpinoptError
from .options import PLOT_FORMATS
from .text import printable


def say(text="", file=None) -> None:
    """Print ``text`` (one line or several) with every control character escaped."""
    stream = sys.stdout if file is None else file
    for line in str(text).split("\n"):
        print(printable(line), file=stream)


def finite(x):
    """Strict JSON: NaN and infinities become null (the message or warnings say why)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite(v) for v in x]
    return x


def print_json(data) -> None:
    """One strict JSON object on stdout (``json.dumps`` writes control characters as ``\\u001b``)."""
    print(json.dumps(finite(data), indent=2, allow_nan=False))


def print_rows(rows, plot=None) -> None:
    """A two-column summary table, and the plot file when one was written."""
    if plot:
        rows = rows + [("plot", plot)]
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        say(f"{k:<{width}}  {v}")


def print_warnings(warnings) -> None:
    for w in warnings:
        say(f"warning: {w}", file=sys.stderr)


def check_output_paths(args) -> None:
    """The files a command will write (``--plot``, ``--csv``), checked before the work: the
    directory exists and is writable, and a plot's extension is one matplotlib writes."""
    from .checks import output_file

    if getattr(args, "plot", None):
        output_file(args.plot, "--plot", PLOT_FORMATS)
    if getattr(args, "csv", None):
        output_file(args.csv, "--csv")


def write_plot(result, path) -> SpinoptError | None:
    """``result.plot(path)``, or the error that stopped it (a disk that filled, a directory removed
    since the check): the caller prints the result first and then this, and exits 2."""
    if not path:
        return None
    try:
        result.plot(path)
    except (OSError, ValueError, RuntimeError) as exc:
        why = getattr(exc, "strerror", None) or str(exc).splitlines()[0][:300]
        return SpinoptError(f"could not write the plot ({why}); the result above is complete: "
                            "rerun with a writable --plot path for the figure", path=path,
                            argument="--plot")
    return None


def write_csv(traj, path: str) -> None:
    """The trajectory's scalar histories as CSV, each column with its unit in the header."""
    import csv

    import numpy as np

    from .models.results import HISTORY_UNITS

    columns = [k for k, v in traj.outputs.items() if np.ndim(v) == 1]
    angle = {k for k in columns if HISTORY_UNITS.get(k) == "rad"}
    header = [f"{k} [deg]" if k in angle else f"{k} [{HISTORY_UNITS.get(k, '1')}]" for k in columns]
    try:
        with open(path, "w", newline="") as fh:
            out = csv.writer(fh)
            out.writerow(header)
            data = [np.degrees(traj.outputs[k]) if k in angle else traj.outputs[k] for k in columns]
            for row in zip(*data):
                out.writerow([f"{x:.10g}" for x in row])
    except OSError as exc:
        raise SpinoptError(f"cannot write the CSV file ({exc.strerror or exc})", path=path,
                           argument="--csv") from None
