"""Input conversion: dtypes, memory layouts, lists and Series give the float64 numbers."""

import numpy as np
import pandas as pd
import pytest

import gyrocompass as g

Y = np.random.default_rng(5).standard_normal(4096)


def deviation(y, **kw):
    return g.allan(y, rate_hz=1, **kw)["deviation"]


def test_contiguous_float64_is_read_in_place_and_left_untouched():
    y = Y.copy()
    y.flags.writeable = False  # a read-only array is accepted: it is only read
    assert np.array_equal(deviation(y), deviation(Y))
    assert np.array_equal(y, Y)


@pytest.mark.parametrize("dtype", [np.float32, np.float16, np.int64, np.int32, np.uint16])
def test_other_real_dtypes_are_their_float64_values(dtype):
    y = (Y * 100).astype(dtype)
    assert np.array_equal(deviation(y), deviation(y.astype(np.float64)))


def test_strided_and_reversed_views():
    assert np.array_equal(deviation(Y[::3]), deviation(Y[::3].copy()))
    assert np.array_equal(deviation(Y[::-1]), deviation(Y[::-1].copy()))
    column = np.asfortranarray(np.column_stack([Y, Y]))[:, 1]
    assert np.array_equal(deviation(column), deviation(Y))


def test_lists_tuples_and_series():
    expected = deviation(Y)
    assert np.array_equal(deviation(Y.tolist()), expected)
    assert np.array_equal(deviation(tuple(Y)), expected)
    assert np.array_equal(deviation(pd.Series(Y)), expected)
    assert np.array_equal(deviation([1, 2, 3, 4, 5, 6, 7, 8]), deviation(np.arange(1.0, 9.0)))


@pytest.mark.parametrize(
    "y, message",
    [
        (np.ones((10, 2)), "one-dimensional"),
        (np.ones(10, dtype=complex), "real numbers"),
        (["a", "b", "c"], "real numbers"),
        (np.array([True, False, True]), "real numbers"),
        ("1,2,3", "real numbers"),
    ],
)
def test_what_is_not_a_real_vector_is_a_type_error(y, message):
    with pytest.raises(TypeError, match=message):
        g.allan(y, rate_hz=1)


def test_process_columns_of_any_dtype():
    from conftest import EXAMPLE

    frame = pd.read_csv(EXAMPLE, comment="#")
    as32 = {"time_s": frame.time_s.to_numpy(), "rate_dph": frame.rate_dph.to_numpy(np.float32),
            "position": frame.position.tolist(), "run": frame.run.tolist()}
    as64 = {**as32, "rate_dph": as32["rate_dph"].astype(np.float64)}
    assert g.process(as32)["cycles"] == g.process(as64)["cycles"]
    with pytest.raises(TypeError, match="one-dimensional"):
        g.process({"time_s": frame.time_s.to_numpy(), "rate_dph": np.zeros((3, 2))})
