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
    count, seconds = progress_during(call)
    # Native code that held the GIL for the whole call would leave this thread one or two
    # loops (Python cannot preempt it); a released GIL lets it loop every 1 ms sleep, so even
    # on a loaded machine (sleeps of a few ms) it loops dozens of times in 0.2 s.
    assert seconds > 0.2, seconds
    assert count >= 20, (count, seconds)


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
