"""`allan` and `allan_fit` against `gyrocompass allan --format json` (identical numbers) and
against AllanTools on the Stable32 vectors of testdata/allan-vectors."""

import gzip

import numpy as np
import pytest

import gyrocompass as g
from conftest import VECTORS

NBS14 = VECTORS / "nbs14" / "nbs14_1000point_freq.txt"
PHASE_DAT = VECTORS / "phasedat" / "PHASE.DAT"
CS5071A = VECTORS / "Cs5071A" / "5071A_phase.txt.gz"
KINDS = ["oadev", "adev", "mdev", "tdev", "hdev", "ohdev", "totdev"]

# AllanTools and this library sum the same terms in a different order (AllanTools integrates
# frequency with a plain cumulative sum, this one with a compensated sum after removing the
# mean; its kernels are blocked and parallel): agreement to a few units in 1e-10 relative is
# floating-point rounding on records of 10³–10⁵ samples.
ALLANTOOLS_RTOL = 1e-9


def columns(doc, *names):
    return [np.array([row[n] for row in doc["taus"]]) for n in names]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("taus", ["octave", "decade", "all"])
def test_rate_record_gives_the_cli_rows(cli, kind, taus):
    expected = cli.json(
        "allan", NBS14, "--rate-hz", "1", "--unit", "raw", "--kind", kind, "--taus", taus
    )
    y = np.loadtxt(NBS14)
    got = g.allan(y, rate_hz=1, unit="raw", kind=kind, taus=taus)
    tau, dev, lo, hi, edf, n = columns(
        expected, "tau_s", "deviation", "ci_low", "ci_high", "edf", "n_terms"
    )
    assert np.array_equal(got["tau_s"], tau)
    assert np.array_equal(got["deviation"], dev)
    assert np.array_equal(got["lo"], lo) and np.array_equal(got["hi"], hi)
    assert np.array_equal(got["edf"], edf) and np.array_equal(got["n_terms"], n)
    alpha = [np.nan if r["noise_alpha"] is None else r["noise_alpha"] for r in expected["taus"]]
    assert np.array_equal(got["alpha"], np.array(alpha, dtype=float), equal_nan=True)
    assert got["noise"] == [r["noise"] for r in expected["taus"]]
    assert (got["kind"], got["unit"], got["n_samples"]) == (
        expected["kind"],
        expected["unit"],
        expected["n_samples"],
    )


def test_phase_record_and_a_second_confidence_level(cli):
    expected = cli.json(
        "allan", PHASE_DAT, "--input", "angle", "--unit", "raw", "--tau0", "1", "--ci", "0.95"
    )
    x = np.loadtxt(PHASE_DAT)
    got = g.allan(x, tau0_s=1, input="angle", unit="raw", ci=0.95)
    lo, hi, dev = columns(expected, "ci95_low", "ci95_high", "deviation")
    assert np.array_equal(got["lo"], lo) and np.array_equal(got["hi"], hi)
    assert np.array_equal(got["deviation"], dev)
    assert got["ci"] == 0.95


def test_gyro_units_and_explicit_taus(cli, tmp_path):
    rng = np.random.default_rng(7)
    y = 0.05 * rng.standard_normal(20_000) + 3.0  # °/s
    path = tmp_path / "rate.txt"
    np.savetxt(path, y, fmt="%.17g")
    expected = cli.json("allan", path, "--rate-hz", "100", "--unit", "dps", "--taus", "0.01,0.1,1,10")
    got = g.allan(y, rate_hz=100, unit="dps", taus=[0.01, 0.1, 1, 10])
    assert np.array_equal(got["deviation"], columns(expected, "deviation")[0])
    assert got["unit"] == "dph"


def test_fit_is_the_cli_fit(cli, tmp_path):
    rng = np.random.default_rng(3)
    y = 0.2 * rng.standard_normal(200_000) + np.cumsum(1e-4 * rng.standard_normal(200_000))
    path = tmp_path / "rate.txt"
    np.savetxt(path, y, fmt="%.17g")
    expected = cli.json("allan", path, "--rate-hz", "10", "--fit")
    assert g.allan_fit(y, rate_hz=10) == expected["fit"]


def test_gaps_pool_the_stretches():
    y = np.random.default_rng(1).standard_normal(5000)
    with pytest.raises(ValueError, match="not a finite number"):
        g.allan(np.where(np.arange(5000) == 100, np.nan, y), rate_hz=1)
    holed = y.copy()
    holed[1000:1010] = np.nan
    got = g.allan(holed, rate_hz=1, gaps=True)
    assert got["n_gaps"] == 1 and got["n_samples"] == 4990
    # Terms never straddle the gap: fewer terms than on the record without it.
    assert got["n_terms"][0] == 4990 - 2


def allantools_octave(function, x):
    taus, devs, _, _ = function(x, rate=1.0, data_type="phase", taus="octave")
    return np.asarray(taus), np.asarray(devs)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("vector", ["PHASE.DAT", "NBS14", "Cs5071A"])
def test_deviations_match_allantools(kind, vector):
    allantools = pytest.importorskip("allantools")
    if vector == "PHASE.DAT":
        x = np.loadtxt(PHASE_DAT)
    elif vector == "NBS14":
        # AllanTools' phase of a frequency record: the cumulative sum from 0.
        x = np.concatenate([[0.0], np.cumsum(np.loadtxt(NBS14))])
    else:
        with gzip.open(CS5071A, "rt") as f:
            x = np.loadtxt(f)[:20_000]
    ours = g.allan(x, tau0_s=1, input="angle", unit="raw", kind=kind, taus="octave")
    taus, devs = allantools_octave(getattr(allantools, kind), x)
    common = np.intersect1d(taus, ours["tau_s"])
    assert len(common) >= 5
    mine = ours["deviation"][np.isin(ours["tau_s"], common)]
    theirs = devs[np.isin(taus, common)]
    np.testing.assert_allclose(mine, theirs, rtol=ALLANTOOLS_RTOL)


def test_bad_data_and_bad_arguments():
    with pytest.raises(ValueError, match="record too short"):
        g.allan([1.0], rate_hz=1)
    with pytest.raises(TypeError, match="unknown deviation"):
        g.allan([1.0, 2.0, 3.0], rate_hz=1, kind="xdev")
    with pytest.raises(TypeError, match="rate_hz or tau0_s"):
        g.allan([1.0, 2.0, 3.0])
    with pytest.raises(TypeError, match="bad tau set"):
        g.allan(np.ones(100), rate_hz=1, taus="fortnightly")
    with pytest.raises(TypeError, match="confidence"):
        g.allan(np.ones(100), rate_hz=1, ci=1.5)
    with pytest.raises(TypeError, match="fit"):
        g.allan_fit(np.ones(100), rate_hz=1, kind="mdev")
