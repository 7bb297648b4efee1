"""The work runs without the GIL (another thread makes progress meanwhile), and Ctrl-C ends a
long call with KeyboardInterrupt."""

import os
import signal
import threading
import time

import numpy as np
import pytest

import gyrocompass as g

BIG = np.random.default_rng(2).standard_normal(4_000_000)


def progress_during(call):
    """Counts the loops of a Python thread while `call` runs in another one."""
    done = threading.Event()
    result = {}

    def work():
        started = time.perf_counter()
        call()
        result["seconds"] = time.perf_counter() - started
        done.set()

    thread = threading.Thread(target=work)
    count = 0
    thread.start()
    while not done.is_set():
        count += 1
        time.sleep(0.001)
    thread.join()
    return count, result["seconds"]


@pytest.mark.parametrize(
    "call",
    [
        lambda: g.allan(BIG, rate_hz=100, kind="totdev"),
        lambda: g.simulate("cvg43-paper", cycles=30, rate_hz=50),
    ],
    ids=["allan", "simulate"],
)
def test_another_thread_runs_during_a_call(call):
    # What one 1 ms sleep of this thread takes on this machine now (a few ms under load).
    started = time.perf_counter()
    for _ in range(50):
        time.sleep(0.001)
    sleep_s = (time.perf_counter() - started) / 50
    count, seconds = progress_during(call)
    # Native code that held the GIL for the whole call would leave this thread one or two
    # loops (Python cannot preempt it); with the GIL released it loops once per sleep, so about
    # seconds / sleep_s times: a quarter of that (and at least 5) is required.
    assert seconds > 5 * sleep_s, (seconds, sleep_s)
    assert count >= max(5, 0.25 * seconds / sleep_s), (count, seconds, sleep_s)


def interrupt_after(seconds):
    timer = threading.Timer(seconds, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    return timer


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to self")
def test_ctrl_c_stops_a_long_simulation():
    started = time.perf_counter()
    g.simulate("cvg43-paper", cycles=30, rate_hz=50)
    full = time.perf_counter() - started
    timer = interrupt_after(0.1)
    started = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        g.simulate("cvg43-paper", cycles=30, rate_hz=50)
    timer.join()
    assert time.perf_counter() - started < 0.1 + full / 2


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to self")
def test_ctrl_c_returns_from_an_allan_analysis():
    timer = interrupt_after(0.1)
    started = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        g.allan(BIG, rate_hz=100, kind="totdev", taus="all")
    timer.join()
    assert time.perf_counter() - started < 1.0
