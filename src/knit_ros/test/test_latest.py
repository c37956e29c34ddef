"""LatestWorker: work off the caller's thread, newest input wins, bounded queue."""
import threading

from knit_ros.latest import LatestWorker


def test_submit_returns_at_once_and_a_flood_runs_only_the_running_and_the_newest_job():
    gate = threading.Event()
    ran, done = [], []
    w = LatestWorker()
    try:
        def job(i):
            def run():
                ran.append(i)
                if i == 0:
                    assert gate.wait(30)
                return i
            return run

        w.submit(job(0), lambda r, e: done.append((r, e)))
        assert _wait(lambda: ran == [0])                 # job 0 is running and blocked
        for i in range(1, 1001):                          # a flood while it runs: returns immediately
            w.submit(job(i), lambda r, e: done.append((r, e)))
        gate.set()
        assert w.wait_idle(30)
        assert ran == [0, 1000]                           # nothing in between was ever run
        assert done == [(1000, None)]                     # job 0 was overtaken: its result is dropped
        assert w.dropped == 1000 and w.completed == 1
    finally:
        w.close()


def test_an_error_is_handed_to_done_and_the_worker_survives():
    out = []
    w = LatestWorker()
    try:
        w.submit(lambda: 1 / 0, lambda r, e: out.append(type(e).__name__))
        assert w.wait_idle(30)
        w.submit(lambda: 7, lambda r, e: out.append(r))
        assert w.wait_idle(30)
        assert out == ["ZeroDivisionError", 7]
    finally:
        w.close()


def _wait(pred, timeout=30.0):
    ev = threading.Event()
    for _ in range(int(timeout / 0.01)):
        if pred():
            return True
        ev.wait(0.01)
    return False
