"""Soak: the default graph (pattern, rest_state, sim, rerun bridge with its web viewer, recorder) on the default
scene made endless (run.duration 0), with every process's memory sampled from /proc.

    tools/run.sh python -m pytest tests/test_soak.py -s              # 2 minutes (CI runs it)
    tools/run.sh python -m pytest -m slow tests/test_soak.py -s      # 1 hour (not in CI)

It asserts bounded memory (RSS growth of every process after warm-up) and what was recorded (bag rows, split
files, .rrd), never speed; it prints the bag and .rrd growth per hour (README "Soak").
"""
import os
import time
from pathlib import Path

import pytest
import yaml

from knit_bridge.bag_reader import BagReader

SCENES = Path(__file__).resolve().parent.parent / 'src' / 'knit_sim' / 'knit_sim' / 'scenes'
WARMUP = 45.0          # s: model built, first factorization, viewer buffers filled
RSS_GROWTH_MB = 120.0  # per process, from the end of the warm-up to the end of the run
VIEWER_LIMIT = '128MiB'


def _tree(root: int) -> dict:
    """pid -> (name, rss in MB) of root's descendants (the nodes and the viewer server)."""
    children = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat') as f:
                ppid = int(f.read().rsplit(')', 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(entry))
    out, todo = {}, list(children.get(root, []))
    while todo:
        pid = todo.pop()
        todo += children.get(pid, [])
        try:
            with open(f'/proc/{pid}/cmdline', 'rb') as f:
                argv = f.read().split(b'\0')
            with open(f'/proc/{pid}/status') as f:
                rss = next(int(line.split()[1]) for line in f if line.startswith('VmRSS:')) / 1024
        except (OSError, StopIteration):
            continue
        out[pid] = (_name(argv), rss)
    return out


def _name(argv) -> str:
    text = [a.decode(errors='replace') for a in argv if a]
    for a in text:
        if a.startswith('__node:='):
            return a.split('=', 1)[1]
    if text and text[0].endswith('rerun'):
        return 'rerun viewer server'
    return ' '.join(text[:2])[-40:]


def soak(tmp_path, knit_up, seconds: float, split_bytes: int, prune: bool = False, max_yarn_rate: float = 0.0,
         rrd_split_bytes: int | None = None):
    scene = yaml.safe_load((SCENES / 'hanging_swatch.yaml').read_text())
    scene['name'] = 'hanging_swatch_endless'
    scene['run']['duration'] = 0.0  # never stops: a steady stream for the whole soak
    scene_file = tmp_path / 'endless.yaml'
    scene_file.write_text(yaml.safe_dump(scene))
    bag, rrd = tmp_path / 'soak', tmp_path / 'soak.rrd'
    params = tmp_path / 'soak_params.yaml'
    params.write_text(yaml.safe_dump({
        'rerun': {'ros__parameters': {'viewer': 'serve', 'rrd_path': str(rrd), 'viewer_memory_limit': VIEWER_LIMIT,
                                      'max_yarn_rate': float(max_yarn_rate),
                                      **({} if rrd_split_bytes is None else {'rrd_max_size': rrd_split_bytes})}},
        'recorder': {'ros__parameters': {'bag_dir': str(bag), 'max_bag_size': int(split_bytes)}}}))
    k = knit_up(str(scene_file), '--params-file', str(params), '--duration', str(seconds))
    t0 = time.monotonic()
    samples = []  # (s since start, {name: RSS MB}) after the warm-up
    while k.proc.poll() is None:
        elapsed = time.monotonic() - t0
        sample = _tree(k.proc.pid)
        if WARMUP <= elapsed < seconds - 3:  # not while the graph shuts down
            samples.append((elapsed, {name: rss for name, rss in sample.values()}))
        if prune:  # the 1-hour run: keep the disk bounded, drop split files once the next one exists
            files = sorted(bag.glob('*.mcap'), key=lambda p: int(p.stem.rpartition('_')[2]))
            for f in files[:-2]:
                f.write_bytes(b'')  # truncate, keep the name that metadata.yaml lists
        time.sleep(min(5.0, max(0.5, seconds / 60)))
    rc, out = k.finish()
    assert rc == 0, out[-4000:]
    assert len(samples) >= 4, 'too few memory samples after the warm-up'
    names = {'pattern', 'rest_state', 'sim', 'rerun', 'recorder', 'rerun viewer server'}
    assert names <= set(samples[-1][1]), f'processes seen: {sorted(samples[-1][1])}'
    # Peak of the first half of the samples after the warm-up against the peak of the second half: a leak
    # shows, a solver's allocations that come and go do not.
    half = len(samples) // 2
    first = {n: max(s[n] for _, s in samples[:half] if n in s) for n in names}
    second = {n: max(s[n] for _, s in samples[half:] if n in s) for n in names}
    report = ', '.join(f'{n} {first[n]:.0f} -> {second[n]:.0f} MB' for n in sorted(names))
    print(f'\npeak RSS, {WARMUP:g}-{samples[half][0]:.0f} s -> {samples[half][0]:.0f}-{samples[-1][0]:.0f} s: {report}')

    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    files = meta['relative_file_paths']
    sizes = sum((bag / f).stat().st_size for f in files)
    counts = {t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']}
    assert counts.get('/knit/yarn_state', 0) >= 20 and counts.get('/knit/sim_diagnostics', 0) >= 20, counts
    assert counts.get('/knit/topology') == 1 and counts.get('/knit/rest_state') == 1, counts
    span = meta['duration']['nanoseconds'] / 1e9
    states = counts['/knit/yarn_state']
    parts = sorted(tmp_path.glob('soak*.rrd'))  # soak.rrd, soak_1.rrd, ...: split at the bridge's rrd_max_size
    rrd_bytes = sum(p.stat().st_size for p in parts)
    print(f'bag: {states} yarn states in {span:.0f} s over {len(files)} files, {sizes / 1e6:.0f} MB '
          f'({sizes / 1e9 * 3600 / span:.1f} GB/h if not pruned); rrd: {rrd_bytes / 1e6:.0f} MB in {len(parts)} '
          f'files ({rrd_bytes / 1e9 * 3600 / span:.1f} GB/h); {states / span:.1f} yarn states/s; per yarn state: '
          f'bag {sizes / states / 1e3:.0f} kB, rrd {rrd_bytes / states / 1e3:.0f} kB')
    for n in names:
        assert second[n] - first[n] < RSS_GROWTH_MB, f'{n} grew {second[n] - first[n]:.0f} MB: {report}'
    assert [f['path'] for f in meta['files']] == files and len(files) >= 2
    if not prune:
        with BagReader(bag) as r:  # every split file is finalized and read as one bag
            assert r.topics['/knit/yarn_state'].message_count == counts['/knit/yarn_state']
    assert parts[0] == rrd and all(p.stat().st_size > 0 for p in parts)
    return counts, parts


def test_soak_two_minutes(ros, tmp_path, knit_up):
    _, parts = soak(tmp_path, knit_up, 120.0, split_bytes=8 * 1024 * 1024, rrd_split_bytes=32 * 1024 * 1024)
    assert len(parts) >= 2, parts  # every yarn state is stored: well over 32 MiB in 2 minutes


@pytest.mark.slow
def test_soak_one_hour(ros, tmp_path, knit_up):
    # Split files are truncated once two newer ones exist, and the .rrd keeps 5 states per simulated second, so
    # the hour fits on a disk even when the sim streams at its full 30 Hz (17 GB/h of bag, see README).
    soak(tmp_path, knit_up, 3600.0, split_bytes=16 * 1024 * 1024, prune=True, max_yarn_rate=5.0)
