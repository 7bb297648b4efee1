"""`simulate` against the logs and truth of `gyrocompass simulate`: the same numbers."""

import json

import numpy as np
import pandas as pd
import pytest

import gyrocompass as g
from conftest import ROOT
from test_process import strip_lines


@pytest.fixture(scope="module")
def campaign(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("sim")
    cli.run(
        "simulate", "--preset", "cvg43-paper", "--seed", "3", "--cycles", "2", "--power-ons", "2",
        "--single-file", "--table-angles", "-o", out,
    )
    return out


def test_arrays_are_the_numbers_of_the_cli_log(campaign):
    log = pd.read_csv(campaign / "campaign.csv", comment="#")
    sim = g.simulate("cvg43-paper", seed=3, cycles=2, power_ons=2)
    assert len(sim["time_s"]) == len(log)
    for column in ["time_s", "rate_dph", "table_azimuth_deg", "table_elevation_deg", "temperature_c"]:
        assert np.array_equal(sim[column], log[column].to_numpy()), column
    assert sim["position"] == [None if isinstance(p, float) else p for p in log.position]
    assert np.array_equal(sim["run"], log.run.to_numpy())


def test_truth_is_the_cli_truth(campaign):
    truth = json.loads((campaign / "truth.json").read_text())
    sim = g.simulate("cvg43-paper", seed=3, cycles=2, power_ons=2)
    for power_on in truth["power_ons"]:
        power_on["files"] = []  # nothing is written
    assert sim["truth"] == truth


def test_processing_the_arrays_is_processing_the_log(cli, campaign):
    expected = cli.json("process", campaign / "campaign.csv", "--latitude", "50.429")
    sim = g.simulate("cvg43-paper", seed=3, cycles=2, power_ons=2)
    got = g.process(sim, latitude_deg=50.429)
    assert strip_lines(got) == strip_lines(expected)


def test_a_carousel_is_the_cli_carousel(cli, tmp_path):
    """A carousel cyclogram: the rows of `simulate --cyclogram` (ROT while turning, the encoder's
    angles), its truth, and its processing."""
    carousel = ROOT / "examples" / "carousel.cyclogram.toml"
    cli.run(
        "simulate", "--preset", "tactical-cvg", "--cyclogram", carousel, "--seed", "5",
        "--cycles", "2", "-o", tmp_path,
    )
    log = pd.read_csv(tmp_path / "power-on-1.csv", comment="#")
    sim = g.simulate("tactical-cvg", seed=5, cycles=2, cyclogram=carousel)
    assert len(sim["time_s"]) == len(log)
    for column in ["time_s", "rate_dph", "table_azimuth_deg", "table_elevation_deg", "temperature_c"]:
        assert np.array_equal(sim[column], log[column].to_numpy()), column
    assert sim["position"] == [None if isinstance(p, float) else p for p in log.position]
    assert "ROT" in sim["position"]
    truth = json.loads((tmp_path / "truth.json").read_text())
    for power_on in truth["power_ons"]:
        power_on["files"] = []
    assert sim["truth"] == truth
    expected = cli.json("process", tmp_path / "power-on-1.csv", "--cyclogram", carousel)
    got = g.process(sim, cyclogram=carousel)
    assert strip_lines(got) == strip_lines(expected)


def test_site_and_rate_arguments():
    sim = g.simulate("ideal", seed=2, latitude_deg=-33.0, azimuth_deg=123.0, cycles=1, rate_hz=10)
    assert (sim["truth"]["latitude_deg"], sim["truth"]["azimuth_deg"]) == (-33.0, 123.0)
    assert np.allclose(np.diff(sim["time_s"][:100]), 0.1)


def test_bad_arguments():
    with pytest.raises(TypeError, match="unknown preset"):
        g.simulate("nope")
    with pytest.raises(TypeError, match="cycles"):
        g.simulate(cycles=0)
    with pytest.raises(TypeError, match="latitude_deg"):
        g.simulate(latitude_deg=95)
    with pytest.raises(FileNotFoundError):
        g.simulate(model="no/such.toml")
