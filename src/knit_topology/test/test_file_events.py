"""The pattern file watch: inotify sees an editor's save at once, the stat poll is the fallback."""
import os
import threading



from knit_topology.live import FileEvents, FileWatch



def test_a_save_wakes_the_callback_and_other_files_in_the_directory_do_not(tmp_path):
    path = tmp_path / "swatch.knit"
    path.write_text("gg\n")
    woken, calls = threading.Event(), []
    events = FileEvents(str(path), lambda: (calls.append(1), woken.set()))
    try:
        assert events.active
        (tmp_path / "other.knit").write_text("ee\n")            # a neighbour's save
        tmp = tmp_path / "swatch.knit.tmp"
        tmp.write_text("ee\n")                                   # an editor's temporary file
        assert not woken.wait(0.2) and not calls
        os.replace(tmp, path)                                    # atomic save
        assert woken.wait(10)
        woken.clear()
        with open(path, "w") as f:                               # in-place save, seen on close
            f.write("gggg\n")
        assert woken.wait(10)
    finally:
        events.close()
    n = len(calls)
    woken.clear()
    path.write_text("eeee\n")
    assert not woken.wait(0.5) and len(calls) == n               # closed: no more calls


def test_a_callback_that_raises_does_not_stop_the_events(tmp_path):
    path = tmp_path / "swatch.knit"
    path.write_text("gg\n")
    woken, calls = threading.Event(), []

    def callback():
        calls.append(1)
        if len(calls) == 1:
            raise RuntimeError("first save")
        woken.set()
    events = FileEvents(str(path), callback)
    try:
        path.write_text("ee\n")
        path.write_text("eg\n")
        assert woken.wait(10) and len(calls) >= 2
    finally:
        events.close()


def test_the_watch_reports_each_change_once_whoever_asks(tmp_path):
    path = tmp_path / "swatch.knit"
    watch = FileWatch(str(path))
    assert not watch.changed()                                   # no file yet
    path.write_text("gg\n")
    answers = []
    threads = [threading.Thread(target=lambda: answers.append(watch.changed())) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert answers.count(True) == 1
    assert not watch.changed()
