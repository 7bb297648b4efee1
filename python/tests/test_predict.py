"""`predict` against `gyrocompass predict --format json`."""

import pytest

import gyrocompass as g
from conftest import ROOT


@pytest.mark.parametrize(
    "options, flags",
    [
        ({"arw_deg_per_sqrt_h": 0.01}, ["--arw", "0.01"]),
        (
            {
                "azimuth_deg": 18.887,
                "arw_deg_per_sqrt_h": 0.002,
                "bias_instability_dph": 0.01,
                "reduction": "paper",
                "rate_hz": 10,
                "scale_v": 0.797,
            },
            ["--azimuth", "18.887", "--arw", "0.002", "--bias-instability", "0.01",
             "--reduction", "paper", "--rate-hz", "10", "--scale-v", "0.797"],
        ),
    ],
)
def test_prediction_is_the_cli_document(cli, options, flags):
    assert g.predict(50.429, **options) == cli.json("predict", "--latitude", "50.429", *flags)


def test_a_carousel_is_the_cli_document(cli, monkeypatch):
    monkeypatch.chdir(ROOT)
    carousel = "examples/carousel.cyclogram.toml"
    flags = ["--arw", "0.01", "--bias-instability", "0.05", "--cyclogram", carousel]
    got = g.predict(
        50.429, arw_deg_per_sqrt_h=0.01, bias_instability_dph=0.05, cyclogram=carousel
    )
    assert got == cli.json("predict", "--latitude", "50.429", *flags)
    assert got["carousel"]["revolutions"] == 10


def test_noise_from_a_file_or_from_allan_fit(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    expected = cli.json("predict", "--latitude", "50.429", "--noise", "examples/cvg43-paper.noise.toml",
                        "--cyclogram", "examples/designed-cvg43.cyclogram.toml")
    got = g.predict(50.429, noise="examples/cvg43-paper.noise.toml",
                    cyclogram="examples/designed-cvg43.cyclogram.toml")
    assert got == expected
    import numpy as np

    y = 0.2 * np.random.default_rng(3).standard_normal(100_000)
    np.savetxt(tmp_path / "rate.txt", y, fmt="%.17g")
    fit_doc = tmp_path / "fit.json"
    r = cli.run("allan", tmp_path / "rate.txt", "--rate-hz", "10", "--fit", "--format", "json")
    fit_doc.write_text(r.stdout)
    expected = cli.json("predict", "--latitude", "45", "--noise", fit_doc)
    assert g.predict(45, noise=g.allan_fit(y, rate_hz=10)) == expected


def test_bad_arguments():
    with pytest.raises(TypeError, match="no noise"):
        g.predict(50.0)
    with pytest.raises(TypeError, match="latitude"):
        g.predict(90.0, arw_deg_per_sqrt_h=0.01)
    with pytest.raises(TypeError, match="reduction"):
        g.predict(50.0, arw_deg_per_sqrt_h=0.01, reduction="median")
    with pytest.raises(TypeError, match="arw_deg_per_sqrt_h"):
        g.predict(50.0, arw_deg_per_sqrt_h=-1.0)
