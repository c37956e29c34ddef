"""Fuzz-style: whatever the input, the parsers return a Topology or raise their typed error."""
import random

import pytest

import knit_topology as kt
from knit_topology.model import LoopKind

ALPHABET_BITS = ["g", "e", "v", "n", "T", "t", "-", "R1", "r-1", "R", "*", "*3", "(", ")", "[", "]", "{",
                 "}*2", "@gauge 7", "#", " ", "\t", "\n", "\r\n", "x", "0", "9", "\u25cb", "\x00"]
KNITOUT_BITS = [";!knitout-2\n", ";;Carriers: 1 2\n", "in 1\n", "inhook 1\n", "releasehook 1\n", "out 1\n",
                "knit + f0 1\n", "knit - b1 1\n", "tuck + f1 1\n", "split + f0 b0 1\n", "xfer f0 b0\n",
                "xfer b0 f1\n", "rack 1\n", "rack -0.5\n", "drop f0\n", "amiss b1\n", "miss + f2 1\n",
                "stitch 5 5\n", "x-speed-number 3\n", "knit + fs1 1\n", "knit + f 1\n", "; c\n", "\n",
                "knit + f-3 2\n", "pause\n", "zzz\n",
                # machine profiles, sliders, extensions (issue 15)
                ";;Machine: SWG091N2\n", ";;Machine: Kniterate\n", ";;Machine: Brother\n", "xfer f1 bs1\n",
                "xfer bs1 f1\n", "xfer fs0 b0\n", "tuck - bs2 1\n", "rack 0.25\n", "rack 7\n", "x-made-up 2\n",
                "x-stitch-number 61\n", "outhook 1\n", ";;X-Thing: 1\n"]


def _check(parse, data):
    try:
        t = parse(data)
    except kt.PatternError as e:
        assert isinstance(str(e), str) and e.code and e.line >= 0 and e.column >= 0
        return None
    assert isinstance(t, kt.Topology)
    return t


@pytest.mark.parametrize("seed", range(4))
def test_random_bytes_never_crash(seed):
    rng = random.Random(seed)
    for _ in range(150):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 60)))
        _check(kt.parse_alphabet, data)
        _check(kt.parse_knitout, b";!knitout-2\n" + data)
        _check(kt.parse, data)


@pytest.mark.parametrize("seed", range(4))
def test_random_token_soup_never_crashes(seed):
    rng = random.Random(100 + seed)
    for _ in range(150):
        _check(kt.parse_alphabet, "".join(rng.choice(ALPHABET_BITS) for _ in range(rng.randrange(1, 25))))
        _check(kt.parse_knitout, ";!knitout-2\n;;Carriers: 1 2\n"
               + "".join(rng.choice(KNITOUT_BITS) for _ in range(rng.randrange(1, 25))))


def _random_valid_rows(rng, width, nrows):
    """Rows of g/e/v/n/- only (no transfers): always a valid pattern on a fresh machine."""
    return ["".join(rng.choice("gevn-") for _ in range(rng.randrange(1, width + 1))) for _ in range(nrows)]


@pytest.mark.parametrize("seed", range(4))
def test_random_valid_patterns_parse_with_invariants(seed):
    rng = random.Random(200 + seed)
    for _ in range(40):
        rows = _random_valid_rows(rng, 12, rng.randrange(1, 10))
        t = kt.parse_alphabet("\n".join(rows))
        ops = sum(len(r) - r.count("-") for r in rows)
        assert len(t.loops) == ops
        assert sum(l.kind == LoopKind.TUCK for l in t.loops) == sum(r.count("v") + r.count("n") for r in rows)
        assert len(t.rows) == sum(1 for r in rows if r.strip("-"))
        # every loop is either pulled through exactly once or still unconsumed at the end
        parents = [p for _, p in t.pull_through_pairs()]
        assert len(parents) == len(set(parents))
        assert sorted(set(parents) | set(t.unconsumed)) == list(range(len(t.loops)))
        assert not set(parents) & set(t.unconsumed)
        # held stacks are exactly the unconsumed loops (no drops in the alphabet)
        assert sorted(i for _, ids in t.held for i in ids) == list(t.unconsumed)


@pytest.mark.parametrize("seed", range(3))
def test_random_valid_patterns_have_matching_knitout(seed):
    """A knitout program written from the same random rows gives the same fabric."""
    rng = random.Random(300 + seed)
    for _ in range(20):
        rows = [r for r in _random_valid_rows(rng, 10, rng.randrange(1, 8)) if r.strip("-")] or ["g"]
        lines = [";!knitout-2", ";;Carriers: 1", "in 1"]
        d = 1
        for r in rows:
            cols = range(len(r)) if d > 0 else range(len(r) - 1, -1, -1)
            for c in cols:
                s = r[c]
                if s != "-":
                    op = "knit" if s in "ge" else "tuck"
                    bed = "f" if s in "gv" else "b"
                    lines.append(f"{op} {'+' if d > 0 else '-'} {bed}{c} 1")
            d = -d
        a = kt.parse_alphabet("\n".join(rows))
        b = kt.parse_knitout("\n".join(lines) + "\n")
        assert kt.fabric_diff(a, b) == "", rows
