"""Type stubs of the gyrocompass package (see docs/python.md)."""

import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

PathLike = Union[str, "os.PathLike[str]"]
ArrayLike = Union[npt.ArrayLike, Sequence[float]]
#: A log file, a mapping of columns (dict of arrays, pandas DataFrame), or a list of these.
Source = Union[PathLike, Mapping[str, Any], Sequence[Union[PathLike, Mapping[str, Any]]]]

class ProcessResult(Dict[str, Any]):
    """The document of ``gyrocompass process --format json``."""

    def cycles_frame(self) -> Any: ...

def allan(
    y: ArrayLike,
    *,
    rate_hz: Optional[float] = None,
    tau0_s: Optional[float] = None,
    kind: str = "oadev",
    taus: Union[str, ArrayLike, None] = None,
    input: str = "rate",
    ci: float = 0.683,
    gaps: bool = False,
    unit: str = "dph",
) -> Dict[str, Any]:
    """Allan-family deviation: arrays ``tau_s``, ``deviation``, ``lo``, ``hi``, ``n_terms``,
    ``edf``, ``alpha``, ``m``, ``alpha_smoothed``, list ``noise``; scalars ``kind``, ``unit``,
    ``tau0_s``, ``n_samples``, ``n_gaps``, ``ci``."""

def allan_fit(
    y: ArrayLike,
    *,
    rate_hz: Optional[float] = None,
    tau0_s: Optional[float] = None,
    kind: str = "oadev",
    taus: Union[str, ArrayLike, None] = None,
    input: str = "rate",
    gaps: bool = False,
    unit: str = "dph",
) -> Dict[str, Any]:
    """The IEEE 952 coefficients with σ: the CLI's ``fit`` object."""

def process(
    source: Source,
    *,
    cyclogram: Optional[PathLike] = None,
    latitude_deg: Optional[float] = None,
    k_ratio: Optional[float] = None,
    calibration: Optional[PathLike] = None,
    estimator: str = "paper",
    reduction: str = "paper",
    trim_fraction: float = 0.1,
    preaverage_s: float = 60.0,
    settle_s: float = 0.0,
    min_dwell_s: float = 30.0,
    max_gap_s: Optional[float] = None,
    bias_model: str = "const-hv",
    noise: Union[PathLike, Mapping[str, Any], None] = None,
    series_gap_h: Optional[float] = None,
    dwell_sigma_dph: Optional[float] = None,
    segmentation: str = "auto",
    table_tolerance_deg: Optional[float] = None,
    segment_margin_s: Optional[float] = None,
    latitude_form: str = "physical",
    lenient: bool = False,
    delimiter: str = ",",
    time_column: str = "time_s",
    time_unit: str = "s",
    rate_column: Optional[str] = None,
    rate_unit: Optional[str] = None,
    rate_scale: float = 1.0,
    revolutions: Optional[int] = None,
    bin_deg: Optional[float] = None,
) -> ProcessResult:
    """The document of ``gyrocompass process --format json``.

    A mapping source has ``time_s``, one of ``rate_dph``/``rate_dps``/``rate_radps``, and
    optionally ``position``, ``table_azimuth_deg``, ``table_elevation_deg``, ``run``,
    ``temperature_c`` and one tilt pair, ``accel_along_mps2`` + ``accel_cross_mps2`` or
    ``base_tilt_x_deg`` + ``base_tilt_y_deg`` (checked as the log's columns are)."""

def cycles_frame(result: Mapping[str, Any]) -> Any:
    """The cycles of a :func:`process` result as a pandas DataFrame."""

def simulate(
    preset: str = "cvg43-paper",
    *,
    seed: int = 1,
    latitude_deg: Optional[float] = None,
    azimuth_deg: Optional[float] = None,
    cycles: Optional[int] = None,
    power_ons: Optional[int] = None,
    rate_hz: Optional[float] = None,
    model: Optional[PathLike] = None,
    cyclogram: Optional[PathLike] = None,
) -> Dict[str, Any]:
    """Arrays ``time_s``, ``rate_dph``, ``table_azimuth_deg``, ``table_elevation_deg``,
    ``temperature_c``, ``run``; list ``position``; dict ``truth``."""

def predict(
    latitude_deg: float,
    *,
    azimuth_deg: float = 0.0,
    arw_deg_per_sqrt_h: Optional[float] = None,
    bias_instability_dph: Optional[float] = None,
    rrw_dph_per_sqrt_h: Optional[float] = None,
    drift_dph_per_h: Optional[float] = None,
    noise: Union[PathLike, Mapping[str, Any], None] = None,
    cyclogram: Optional[PathLike] = None,
    scale_h: float = 1.0,
    scale_v: float = 1.0,
    rate_hz: float = 1.0,
    reduction: str = "mean",
    preaverage_s: float = 60.0,
    settle_s: float = 0.0,
) -> Dict[str, Any]:
    """The document of ``gyrocompass predict --format json``."""

def imu(
    source: Union[PathLike, Mapping[str, Any]],
    *,
    input: str = "auto",
    axes: str = "rfu",
    gyro_columns: Optional[Sequence[str]] = None,
    accel_columns: Optional[Sequence[str]] = None,
    gyro_unit: Optional[str] = None,
    accel_unit: Optional[str] = None,
    time_column: Optional[str] = None,
    sample_rate_hz: Optional[float] = None,
    delimiter: str = ",",
    use_accel: bool = True,
    gyro_bias_dph: Optional[Sequence[float]] = None,
    accel_bias_mps2: Optional[Sequence[float]] = None,
    calibration: Optional[PathLike] = None,
    window_s: float = 60.0,
    block_s: float = 1.0,
    noise_batch_s: float = 10.0,
    variance_factor: float = 6.0,
    rate_sigma: float = 4.0,
    guard_s: float = 3.0,
    min_quiet_s: float = 10.0,
    detect: bool = True,
) -> Dict[str, Any]:
    """The document of ``gyrocompass imu --format json``."""
