"""Names that moved between the dependency versions spinopt supports, and the optional imports."""

import importlib

import numpy as np

from .errors import SpinoptError

# NumPy 2.0 renamed trapz to trapezoid (trapz is deprecated there and gone in later releases).
trapezoid = getattr(np, "trapezoid", None) or np.trapz


def optional_import(module: str, what: str, install: str):
    """``module`` imported, or a SpinoptError saying that ``what`` needs it and how to install it
    (pandas for ``to_pandas``, pyarrow for Parquet, dask for a cluster)."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise SpinoptError(f"{what} needs {module.split('.')[0]}, which is not installed here "
                           f"({exc}); install it with: pip install {install}") from None
