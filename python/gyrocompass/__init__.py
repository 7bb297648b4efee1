"""gyrocompass: single-axis gyro north finding, noise analysis and simulation from Python.

The functions return what the ``gyrocompass`` command line computes, from the same Rust
library: :func:`process`, :func:`predict` and :func:`imu` the documents of ``--format json``
(as dicts), :func:`allan` NumPy arrays of the rows of ``gyrocompass allan``, :func:`simulate`
the rows of ``gyrocompass simulate`` as arrays, without files. See docs/python.md.

Errors: bad data raises ``ValueError`` with the CLI's one-line message, a bad argument
``TypeError``, a missing file ``FileNotFoundError``. The work runs without the GIL; Ctrl-C
interrupts it.
"""

from __future__ import annotations

from typing import Any

from . import _gyrocompass
from ._gyrocompass import __version__, allan, allan_fit, imu, predict, simulate

__all__ = [
    "ProcessResult",
    "__version__",
    "allan",
    "allan_fit",
    "cycles_frame",
    "imu",
    "predict",
    "process",
    "simulate",
]


class ProcessResult(dict):
    """The document of ``gyrocompass process --format json``, a dict, with :meth:`cycles_frame`."""

    def cycles_frame(self) -> Any:
        """The cycles as a pandas DataFrame (see :func:`cycles_frame`)."""
        return cycles_frame(self)


def process(source: Any, **options: Any) -> ProcessResult:
    return ProcessResult(_gyrocompass.process(source, **options))


process.__doc__ = _gyrocompass.process.__doc__


# The scalar fields of a cycle that make the DataFrame's columns, in the JSON's order; nested
# blocks (``dwells``, ``lsq``, ...) stay in the dict.
def cycles_frame(result: dict) -> Any:
    """The cycles of a :func:`process` result as a pandas DataFrame, one row per cycle.

    Columns are the cycles' scalar fields (``series``, ``index``, ``start_s``, ``azimuth_deg``,
    ``azimuth_sigma_deg``, ``latitude_deg``, ...) plus the ``lsq`` block's as ``lsq_*``; the
    nested lists (``dwells``, ``warnings``) are left out. Needs pandas (``pip install pandas``).
    """
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - exercised without pandas only
        raise ImportError("cycles_frame needs pandas: pip install pandas") from e
    rows = []
    for cycle in result["cycles"]:
        row = {k: v for k, v in cycle.items() if not isinstance(v, (dict, list))}
        lsq = cycle.get("lsq")
        if isinstance(lsq, dict):
            row.update(
                {f"lsq_{k}": v for k, v in lsq.items() if not isinstance(v, (dict, list))}
            )
        rows.append(row)
    return pd.DataFrame(rows)
