"""knit_ros.ticker: work off the executor, once per kick, kicks during a run coalesced, errors reported."""
import threading

from knit_ros.ticker import Ticker


def test_kicks_during_a_run_coalesce_and_an_error_is_reported_and_survived():
    started, release, failed, third = threading.Event(), threading.Event(), threading.Event(), threading.Event()
    calls, errors = [], []

    def fn():
        calls.append(len(calls))
        if len(calls) == 1:
            started.set()
            assert release.wait(30)
        elif len(calls) == 2:
            raise RuntimeError("boom")
        else:
            third.set()

    def on_error(exc):
        errors.append(exc)
        failed.set()

    t = Ticker(fn, on_error, name="test-ticker")
    t.kick()
    assert started.wait(30)
    for _ in range(50):            # while the first run is held: one more run afterwards, not 50
        t.kick()
    release.set()
    assert failed.wait(30) and [str(e) for e in errors] == ["boom"]
    t.kick()                       # the thread survived the error
    assert third.wait(30)
    assert t.close(30) and calls == [0, 1, 2] and t.runs == 3
    t.kick()                       # after close: nothing runs
    assert calls == [0, 1, 2]
