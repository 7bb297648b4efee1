"""`imu` against `gyrocompass imu --format json`, on the PSINS record and on a CSV/arrays."""

import numpy as np
import pytest

import gyrocompass as g
from conftest import LASERGYRO, ROOT

OMEGA_DPH = 15.041067
G_MPS2 = 9.80665


def test_psins_record_is_the_cli_document(cli, monkeypatch):
    monkeypatch.chdir(ROOT)
    path = LASERGYRO.relative_to(ROOT)
    assert g.imu(str(path)) == cli.json("imu", path)
    assert g.imu(str(path), window_s=120, detect=False) == cli.json(
        "imu", path, "--window", "120s", "--no-detect"
    )


@pytest.fixture(scope="module")
def static_record():
    """A level IMU at 50° N heading 30°, RFU axes, white noise: times, gyro °/h, accel m/s²."""
    rng = np.random.default_rng(11)
    n = 3000
    lat, heading = np.radians(50.0), np.radians(30.0)
    north, up = OMEGA_DPH * np.cos(lat), OMEGA_DPH * np.sin(lat)
    # Body x right, y forward: the forward axis points at `heading` east of north.
    gyro = np.tile([-north * np.sin(heading), north * np.cos(heading), up], (n, 1))
    gyro += 0.01 * rng.standard_normal((n, 3))
    accel = np.tile([0.0, 0.0, G_MPS2], (n, 1)) + 1e-4 * rng.standard_normal((n, 3))
    return np.arange(n) * 0.1, gyro, accel


def test_arrays_give_the_numbers_of_the_csv(cli, tmp_path, static_record):
    t, gyro, accel = static_record
    path = tmp_path / "imu.csv"
    header = "time_s,gx_dph,gy_dph,gz_dph,ax_mps2,ay_mps2,az_mps2"
    np.savetxt(path, np.column_stack([t, gyro, accel]), delimiter=",", header=header,
               comments="", fmt="%.17g")
    expected = cli.json("imu", path)
    got = g.imu({"time_s": t, "gyro": gyro, "accel": accel})
    expected.pop("input")
    assert got.pop("input") == {"path": "arrays", "format": "arrays", "gyro_unit": "dph",
                                "accel_unit": "mps2"}
    assert got == expected
    assert abs(got["heading_deg"] - 30.0) < 1.0


def test_bad_data_and_arguments(static_record):
    t, gyro, accel = static_record
    bad = gyro.copy()
    bad[5, 1] = np.inf
    with pytest.raises(ValueError, match=r"^arrays:6:3: a value is not finite"):
        g.imu({"time_s": t, "gyro": bad})
    with pytest.raises(TypeError, match=r"shape \(n, 3\)"):
        g.imu({"time_s": t, "gyro": gyro[:, :2]})
    with pytest.raises(TypeError, match="axes"):
        g.imu({"time_s": t, "gyro": gyro}, axes="ned")
    with pytest.raises(FileNotFoundError):
        g.imu("no/such.imu")
