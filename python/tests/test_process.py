"""`process` against `gyrocompass process --format json`: identical documents."""

import math

import numpy as np
import pandas as pd
import pytest

import gyrocompass as g
from conftest import EXAMPLE, ROOT


def strip_lines(doc):
    """The document without what names the input's rows (file lines vs array rows) and source."""
    doc = dict(doc)
    doc.pop("input")
    cycles = []
    for c in doc["cycles"]:
        c = dict(c)
        c["dwells"] = [{k: v for k, v in d.items() if k != "lines"} for d in c["dwells"]]
        cycles.append(c)
    doc["cycles"] = cycles
    doc["series"] = [{k: v for k, v in s.items() if k != "source"} for s in doc["series"]]
    return doc


@pytest.mark.parametrize(
    "options, flags",
    [
        ({"latitude_deg": 50.429}, ["--latitude", "50.429"]),
        (
            {"latitude_deg": 50.429, "k_ratio": 0.797, "reduction": "median", "settle_s": 10},
            ["--latitude", "50.429", "--k-ratio", "0.797", "--reduction", "median", "--settle", "10"],
        ),
        (
            {"estimator": "lsq-linear", "bias_model": "linear"},
            ["--estimator", "lsq-linear", "--bias-model", "linear"],
        ),
        (
            {"estimator": "gls", "noise": ROOT / "examples" / "cvg43-paper.noise.toml"},
            ["--estimator", "gls", "--noise", "examples/cvg43-paper.noise.toml"],
        ),
    ],
)
def test_a_log_gives_the_cli_document(cli, options, flags, monkeypatch):
    # Paths are echoed as given: give them as the CLI is given them.
    monkeypatch.chdir(ROOT)
    if "noise" in options:
        options = {**options, "noise": "examples/cvg43-paper.noise.toml"}
    expected = cli.json("process", "examples/paper-campaign.csv", *flags)
    assert g.process("examples/paper-campaign.csv", **options) == expected


def test_a_list_of_logs_is_one_campaign(cli, tmp_path, monkeypatch):
    cli.run("simulate", "--preset", "cvg43-paper", "--seed", "5", "--cycles", "2", "-o", tmp_path)
    monkeypatch.chdir(tmp_path)
    logs = ["power-on-1.csv", "power-on-2.csv"]
    expected = cli.json("process", *logs, "--latitude", "50.429", cwd=tmp_path)
    assert g.process(logs, latitude_deg=50.429) == expected
    assert len(expected["series"]) == 2


def test_arrays_give_the_numbers_of_the_log(cli):
    expected = cli.json("process", "examples/paper-campaign.csv", "--latitude", "50.429")
    frame = pd.read_csv(EXAMPLE, comment="#")
    got = g.process(frame, latitude_deg=50.429)
    assert strip_lines(got) == strip_lines(expected)
    # The same columns as a dict of NumPy arrays and lists.
    columns = {
        "time_s": frame.time_s.to_numpy(),
        "rate_dph": frame.rate_dph.tolist(),
        "position": [None if isinstance(p, float) else p for p in frame.position],
        "temperature_c": frame.temperature_c.to_numpy(np.float64),
        "run": frame.run.tolist(),
    }
    assert strip_lines(g.process(columns, latitude_deg=50.429)) == strip_lines(expected)
    # Rows are named arrays:ROW (from 1) where the CLI names file lines.
    first = got["cycles"][0]["dwells"][0]["lines"]
    assert first[0] == expected["cycles"][0]["dwells"][0]["lines"][0] - 3
    assert got["input"]["files"][0]["path"] == "arrays"


def test_rates_in_other_units_are_converted_as_the_reader_converts_them(cli, tmp_path):
    frame = pd.read_csv(EXAMPLE, comment="#")
    frame["rate_dps"] = frame.pop("rate_dph") / 3600.0
    path = tmp_path / "dps.csv"
    frame.to_csv(path, index=False, float_format="%.17g")
    expected = cli.json("process", path)
    assert strip_lines(g.process(frame)) == strip_lines(expected)


def test_cycles_frame_is_one_row_per_cycle():
    result = g.process(str(EXAMPLE), latitude_deg=50.429)
    frame = result.cycles_frame()
    assert len(frame) == len(result["cycles"]) == 6
    assert list(frame["azimuth_deg"]) == [c["azimuth_deg"] for c in result["cycles"]]
    assert "lsq_azimuth_deg" in frame.columns and "dwells" not in frame.columns
    assert g.cycles_frame(result).equals(frame)


def test_bad_data_is_a_value_error_with_the_cli_message(cli, tmp_path):
    frame = pd.read_csv(EXAMPLE, comment="#")
    frame.loc[20, "rate_dph"] = math.nan
    path = tmp_path / "bad.csv"
    frame.to_csv(path, index=False, float_format="%.17g")
    code, message = cli.error("process", path)
    assert code == 1
    with pytest.raises(ValueError) as e:
        g.process(str(path))
    assert str(e.value) == message
    with pytest.raises(ValueError, match=r"^arrays:21:2: column rate_dph: NaN or infinite value"):
        g.process(frame)
    # Lenient: skipped and counted, as the CLI's --lenient.
    assert g.process(frame, lenient=True)["input"]["rows_skipped"] == 1


def test_time_going_backwards_and_unknown_labels_are_named(cli):
    t = np.arange(10.0)
    t[5] = 1.0
    with pytest.raises(ValueError, match=r"^arrays:6:1: time goes backwards: 1 s after 4 s"):
        g.process({"time_s": t, "rate_dph": np.zeros(10)})
    with pytest.raises(ValueError, match=r"^arrays:1:3: unknown position label \"X\""):
        g.process({"time_s": np.arange(2.0), "rate_dph": [0, 0], "position": ["X", None]})


def test_bad_arguments_are_type_errors():
    with pytest.raises(TypeError, match="estimator"):
        g.process(str(EXAMPLE), estimator="nope")
    with pytest.raises(TypeError, match="latitude_deg"):
        g.process(str(EXAMPLE), latitude_deg=91)
    with pytest.raises(TypeError, match="needs noise"):
        g.process(str(EXAMPLE), estimator="gls")
    with pytest.raises(TypeError, match="no time_s"):
        g.process({"rate_dph": [1.0]})
    with pytest.raises(ValueError, match="column rate_dph has 1 rows where time_s has 2"):
        g.process({"time_s": [1.0, 2.0], "rate_dph": [1.0]})
    with pytest.raises(TypeError):
        g.process(str(EXAMPLE), settle_s="ten")
    with pytest.raises(FileNotFoundError, match="no/such.csv: no such file"):
        g.process("no/such.csv")


def _log_columns(path):
    """A simulated log's columns as NumPy arrays (position: str or None)."""
    lines = [line for line in path.read_text().splitlines() if not line.startswith("#")]
    table = np.genfromtxt(lines, delimiter=",", names=True, dtype=None, encoding="utf-8")
    columns = {name: table[name] for name in table.dtype.names}
    columns["position"] = [p or None for p in columns["position"].tolist()]
    return columns


def test_tilt_arrays_give_the_numbers_of_the_log(cli, tmp_path):
    r = cli.run(
        "simulate", "--preset", "cvg43-paper", "--tilt-sensor", "accelerometer", "-o", tmp_path
    )
    assert r.returncode == 0, r.stderr
    logs = sorted(tmp_path.glob("power-on-*.csv"))
    assert len(logs) == 2
    expected = cli.json("process", *logs, "--latitude", "50.429")
    sources = [_log_columns(p) for p in logs]
    assert {"accel_along_mps2", "accel_cross_mps2"} <= set(sources[0])
    got = g.process(sources, latitude_deg=50.429)
    layouts = [f["layout"] for f in got["input"]["files"]]
    assert layouts == [f["layout"] for f in expected["input"]["files"]]
    assert [l["tilt_columns"] for l in layouts] == ["accel", "accel"]
    assert strip_lines(got) == strip_lines(expected)
    assert all(c["tilt"] is not None for c in got["cycles"])
    # Without the pair the numbers differ: the tilt is used.
    for s in sources:
        del s["accel_along_mps2"], s["accel_cross_mps2"]
    assert strip_lines(g.process(sources, latitude_deg=50.429)) != strip_lines(expected)


def test_half_a_tilt_pair_is_the_cli_error(cli, tmp_path):
    frame = pd.read_csv(EXAMPLE, comment="#")
    frame["base_tilt_x_deg"] = 0.01
    path = tmp_path / "half.csv"
    frame.to_csv(path, index=False, float_format="%.17g")
    code, message = cli.error("process", path)
    assert code == 1
    assert message == f"{path}: the header has base_tilt_x_deg but not base_tilt_y_deg: tilt columns come in pairs"
    with pytest.raises(ValueError) as e:
        g.process(frame)
    assert str(e.value) == message.replace(str(path), "arrays")


def test_a_carousel_log_gives_the_cli_document(cli, tmp_path, monkeypatch):
    """A carousel (continuous rotation) goes through `process`'s carousel mode, as the CLI's."""
    carousel = ROOT / "examples" / "carousel.cyclogram.toml"
    r = cli.run(
        "simulate", "--preset", "tactical-cvg", "--cyclogram", carousel, "--cycles", "2",
        "-o", tmp_path,
    )
    assert r.returncode == 0, r.stderr
    monkeypatch.chdir(tmp_path)
    logs = sorted(p.name for p in tmp_path.glob("power-on-*.csv"))
    expected = cli.json("process", *logs, "--cyclogram", carousel, cwd=tmp_path)
    got = g.process(logs, cyclogram=carousel)
    assert got == expected
    assert all(c["carousel"]["revolutions"] == 10 for c in got["cycles"])
    # GLS of the groups' bins (noise=, bin_deg=) and revolutions= are the CLI's
    # --estimator gls --noise, --bin-deg and --revolutions.
    noise = ROOT / "examples" / "cvg43-paper.noise.toml"
    expected = cli.json(
        "process", *logs, "--cyclogram", carousel, "--estimator", "gls", "--noise", noise,
        "--revolutions", "5", "--bin-deg", "12", cwd=tmp_path,
    )
    got = g.process(
        logs, cyclogram=carousel, estimator="gls", noise=noise, revolutions=5, bin_deg=12,
    )
    assert got == expected
    assert got["estimator"] == "gls"
    assert all(c["carousel"]["revolutions"] == 5 for c in got["cycles"])
    assert all(c["carousel"]["sigma_source"] == "noise-model" for c in got["cycles"])
    with pytest.raises(TypeError, match="revolutions groups the turns of a carousel"):
        g.process(str(EXAMPLE), revolutions=2)
    with pytest.raises(TypeError, match="bin_deg sets the bins"):
        g.process(logs, cyclogram=carousel, bin_deg=12)
