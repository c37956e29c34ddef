"""Bad input: a typed error that says what and where."""
import pickle

import pytest

import knit_topology as kt
from knit_topology import errors as E
from knit_topology import parse_alphabet as pa


def err(text, cls=kt.PatternError, **kw):
    with pytest.raises(cls) as e:
        pa(text, source="pattern.knit", **kw)
    return e.value


def test_unknown_symbol_names_symbol_line_and_column():
    e = err("gggg\n# comment\ngg  ggxg\n", E.PatternSyntaxError)
    assert (e.line, e.column, e.code) == (3, 7, "unknown-symbol")
    assert str(e) == "pattern.knit:3:7: unknown symbol 'x' (expected one of g e v n T t R r -)"
    assert isinstance(e, ValueError)


def test_unknown_unicode_symbol():
    e = err("gg\u25cbg")
    assert (e.line, e.column) == (1, 3) and "'\u25cb'" in str(e)


@pytest.mark.parametrize("text,line,col,code", [
    ("R g", 1, 2, "syntax"),                 # shift without a number
    ("g*", 1, 3, "syntax"),                  # repeat without count
    ("g*0", 1, 3, "bad-number"),
    ("(gg", 1, 4, "unbalanced"),
    ("gg)", 1, 3, "unbalanced"),
    ("[ge", 1, 1, "unbalanced"),
    ("[gv]", 1, 3, "bad-cell"),              # two front ops at one needle
    ("[]", 1, 1, "bad-cell"),
    ("[g-]", 1, 3, "bad-cell"),
    ("gg R1", 1, 4, "shift-position"),
    ("{\ngg\n", 1, 1, "unbalanced"),
    ("gg\n}*2", 2, 1, "unbalanced"),
    ("{\ngg\n}", 3, 2, "syntax"),           # close needs *N
    ("{gg}*2 g", 1, 8, "syntax"),
    ("gg\n@gauge 7", 2, 1, "header"),        # header after rows
    ("@guage 7\ngg", 1, 1, "header"),
    ("@gauge seven\ngg", 1, 1, "header"),
    ("@gauge 7\n@gauge 8\ngg", 2, 1, "header"),
    ("@direction up\ng", 1, 1, "header"),
    ("g*9999999999", 1, 3, "bad-number"),
])
def test_syntax_errors_where(text, line, col, code):
    e = err(text, E.PatternSyntaxError)
    assert (e.line, e.column, e.code) == (line, col, code), str(e)


def test_shift_beyond_racking_limit():
    e = err("gg\nR3\nR2 gg", E.MachineError)
    assert (e.line, e.column, e.code) == (3, 1, "rack-limit")
    assert "racking 5" in str(e) and "±4" in str(e)
    assert err("r3\nr2", E.MachineError, max_rack=4).code == "rack-limit"
    assert len(pa("R5 -----g", max_rack=5).loops) == 1


def test_transfer_from_empty_needle():
    # a no-op with a warning by default (as on a machine); an error on request
    t = pa("g-g\n-t-")
    assert t.transfers == () and [(w.code, w.line, w.column) for w in t.warnings] == [("empty-transfer", 2, 2)]
    e = err("g-g\n-t-", E.MachineError, empty_transfer="error")
    assert (e.line, e.column, e.code) == (2, 2, "empty-transfer")
    assert "empty front needle 1" in str(e)
    e = err("gg\n-T", E.MachineError, empty_transfer="error")
    assert "empty back needle 1" in str(e)
    assert pa("g-g\n-t-", allow_empty_transfer=True).transfers == ()
    assert pa("g-g\n-t-", empty_transfer="ignore").warnings == ()


def test_rear_needle_outside_bed_when_racked():
    e = err("R2 ee", E.MachineError)  # rear needles -2, -1 do not exist
    assert (e.line, e.column, e.code) == (1, 4, "needle-out-of-bed")


def test_row_wider_than_bed():
    e = err("g" * 201, E.MachineError)
    assert (e.line, e.column, e.code) == (1, 201, "too-wide")
    e = err("gg\n(ge)*101", E.MachineError)
    assert (e.line, e.code) == (2, "too-wide")
    e = err("(g*100)*99999999", E.MachineError)  # refused before expanding
    assert e.code == "too-wide"


@pytest.mark.parametrize("text", ["", "   \n\n", "# only a comment\n", "@gauge 7\n"])
def test_empty_pattern(text):
    e = err(text, E.PatternSyntaxError)
    assert e.code == "empty"


def test_non_utf8_bytes_line_and_column():
    e = err(b"gg\ngg\xffg\n", E.PatternEncodingError)
    assert (e.line, e.column, e.code) == (2, 3, "encoding")
    assert "0xff" in str(e)


def test_size_limits():
    e = err(b"g" * 2000, E.LimitError, max_bytes=1000)
    assert e.code == "too-large"
    e = err("g" * 2000, E.LimitError, max_bytes=1000)
    assert e.code == "too-large"
    e = err("{\n{\ng\n}*1000\n}*1000", E.LimitError)
    assert e.code == "too-many-rows"
    e = err("{g*100}*100", E.LimitError, max_loops=5000)
    assert e.code == "too-many-loops"
    e = err("{\n" * 40 + "g\n" + "}*1\n" * 40, E.PatternSyntaxError)
    assert e.code == "too-deep"
    e = err("(" * 40 + "g" + ")" * 40, E.PatternSyntaxError)
    assert e.code == "too-deep"


def test_load_file_checks_size_before_reading(tmp_path, monkeypatch):
    p = tmp_path / "big.knit"
    p.write_bytes(b"g\n" * 600_000)  # 1.2 MB > the 1 MiB limit given below
    import builtins
    real_open = builtins.open

    def no_open(path, *a, **k):  # reading the file at all would be a failure of the check
        if str(path) == str(p):
            raise AssertionError("opened a file over the size limit")
        return real_open(path, *a, **k)

    monkeypatch.setattr(builtins, "open", no_open)
    with pytest.raises(kt.LimitError) as e:
        kt.load_file(p, max_bytes=1 << 20)
    assert e.value.source == str(p) and "bytes" in str(e.value)
    assert e.value.limit == "max_bytes" and "max_bytes" in str(e.value)


def test_missing_file_is_typed(tmp_path):
    with pytest.raises(kt.PatternError) as e:
        kt.load_file(tmp_path / "nope.knit")
    assert e.value.code == "io"


def test_unknown_limit_keyword():
    with pytest.raises(TypeError):
        pa("g", max_width=3)


def test_error_pickles_and_str_without_position():
    e = kt.MachineError("bad", source="x.k", line=4, column=2, code="rack-limit")
    f = pickle.loads(pickle.dumps(e))
    assert (type(f), str(f), f.code, f.line, f.column) == (kt.MachineError, "x.k:4:2: bad", "rack-limit", 4, 2)
    assert str(kt.PatternError("m", source="s")) == "s: m"
    assert str(kt.PatternError("m", source="s", line=3)) == "s:3: m"


def test_error_in_repeated_block_names_expanded_line():
    e = err("gg\n{\n-t\n}*2", E.MachineError, empty_transfer="error")  # the 2nd repeat empties nothing
    assert (e.line, e.column, e.code) == (3, 2, "empty-transfer")
    assert "pattern line 3 after expanding repeats" in str(e)


@pytest.mark.parametrize("text", ["()*999999999", "(())*999999999", "{\n}*999999999",
                                  "{\n{\n# nothing\n}*99999\n}*99999"])
def test_empty_repeats_are_refused_not_spun(text):
    e = err(text, E.PatternSyntaxError)
    assert "empty" in e.message
