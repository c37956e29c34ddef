"""Issue 13: budgets that bound work. Each oversized input gets its typed LimitError within a bounded number
of operations (counted here, never timed), and transfers cost O(1) whatever the stack."""
import pytest

import knit_topology as kt
from knit_topology import alphabet
from knit_topology.machine import Machine


@pytest.fixture
def ops(monkeypatch):
    """Counts of machine operations and compiled alphabet rows."""
    n = {"knit": 0, "tuck": 0, "xfer": 0, "rows": 0}
    for name in ("knit", "tuck", "xfer"):
        real = getattr(Machine, name)

        def spy(self, *a, _real=real, _name=name):
            n[_name] += 1
            return _real(self, *a)
        monkeypatch.setattr(Machine, name, spy)
    real_row = alphabet._Parser.row

    def row(self, *a):
        n["rows"] += 1
        return real_row(self, *a)
    monkeypatch.setattr(alphabet._Parser, "row", row)
    return n


def test_13_bytes_of_repeats_refused_from_the_count(ops):
    with pytest.raises(kt.LimitError) as e:
        kt.parse_alphabet("{g*200}*2500")
    assert (e.value.limit, e.value.count, e.value.value) == ("max_loops", 500_000, 200_000)
    assert "max_loops" in str(e.value) and "raise it" in str(e.value)
    assert ops["knit"] == 0 and ops["rows"] == 1          # one row compiled, no machine work


def test_34_byte_tuck_stack_transferred_back_and_forth(ops):
    text = "{v*200}*2400\n{\nt*200\nT*200\n}*1900\n"
    with pytest.raises(kt.LimitError) as e:
        kt.parse_alphabet(text)
    assert e.value.limit == "max_loops" and ops["tuck"] == 0
    # with the loop budget raised, the transfer count refuses it, still before the machine runs
    with pytest.raises(kt.LimitError) as e:
        kt.parse_alphabet(text, max_loops=10**6)
    assert (e.value.limit, e.value.count) == ("max_transfers", 760_000) and ops["tuck"] == 0
    # with both raised, the stack height stops it as soon as one needle holds more than max_stack loops
    with pytest.raises(kt.LimitError) as e:
        kt.parse_alphabet(text, max_loops=10**6, max_transfers=10**7)
    assert (e.value.limit, e.value.count) == ("max_stack", 65)
    assert ops["tuck"] == 64 * 200 + 1 and ops["xfer"] == 0


def test_transfers_move_stacks_without_copying():
    # 60 stacked tucks on 200 needles, moved back and forth 100 times: 20,000 transfers carry 1.2 M loop ids
    text = "{v*200}*60\n{\nt*200\nT*200\n}*50\n"
    t = kt.parse_alphabet(text)
    st = t.stats
    assert st["transfers"] == 20_000 and st["loop_moves"] == 20_000 * 60
    assert st["ids_copied"] == 0 and st["max_stack"] == 60
    assert len(t.transfers[-1].loops) == 60


def test_stacking_onto_a_held_needle_copies_the_smaller_stack_only():
    # f1 holds its loop and 5 tucks; f0's loop goes to b0, then (racked by 1) onto f1
    t = kt.parse_alphabet("gg\n{-v}*5\nt-\nR1\n-T\n")
    st = t.stats
    assert st["ids_copied"] == 1 and st["max_stack"] == 7   # 1 loop appended to the stack of 6
    assert t.held == (((kt.Bed.FRONT, 1), (0, 1, 2, 3, 4, 5, 6)),)
    assert t.warnings == ()                                  # legacy has no loops-per-needle warning
    w = kt.parse_alphabet("gg\n{-v}*5\nt-\nR1\n-T\n", machine="swg_vbed").warnings
    assert [(x.code, x.line, x.count) for x in w] == [("needle-overload", 2, 3)]  # 5 and 6 loops held, 7 after T


def test_loop_moves_budget_bounds_the_transfer_record():
    text = "{v*100}*60\n{\nt*100\nT*100\n}*100\n"     # 20,000 transfers of 60 loops = 1.2 M ids
    with pytest.raises(kt.LimitError) as e:
        kt.parse_alphabet(text, max_loop_moves=100_000)
    assert e.value.limit == "max_loop_moves" and e.value.count <= 100_000 + 60


def test_one_mib_alphabet_file_gets_its_limit_error_after_a_bounded_number_of_lines(tmp_path, ops):
    p = tmp_path / "big.knit"
    p.write_text(("g" * 100 + "\n") * ((1 << 20) // 101))
    assert p.stat().st_size > 1_000_000
    with pytest.raises(kt.LimitError) as e:
        kt.load_file(p)
    assert e.value.limit == "max_loops" and e.value.line == 2001
    assert ops["rows"] == 0 and ops["knit"] == 0           # refused by the pre-scan: no line compiled
    p.write_text("g\n" * 500_000)
    with pytest.raises(kt.LimitError) as e:
        kt.load_file(p)
    assert (e.value.limit, e.value.line) == ("max_rows", 10_001)


def test_repeats_past_the_prescan_are_refused_as_they_are_read(ops):
    # 100 short lines pass the symbol pre-scan; their repeats cross the budget at line 21
    with pytest.raises(kt.LimitError) as e:
        kt.parse_alphabet("{g*200}*50\n" * 100)
    assert (e.value.limit, e.value.line) == ("max_loops", 21) and ops["rows"] == 21 and ops["knit"] == 0


def test_nested_repeats_are_counted_while_open():
    # the inner block alone is over the row budget: refused when it closes, before the outer one is read
    with pytest.raises(kt.LimitError) as e:
        kt.parse_alphabet("{\n{\ng\n}*20000\ngg\n" + "g\n" * 100 + "}*2\n")
    assert (e.value.limit, e.value.line, e.value.count) == ("max_rows", 4, 20_000)


def test_budgets_are_arguments_and_errors_pickle():
    import pickle

    assert kt.parse_alphabet("{g*20}*100", max_loops=2_000).stats["loops"] == 2_000
    with pytest.raises(kt.LimitError) as e:
        kt.parse_alphabet("g\ng\ng", max_rows=2)
    e2 = pickle.loads(pickle.dumps(e.value))
    assert (e2.limit, e2.count, e2.value, str(e2)) == ("max_rows", 3, 2, str(e.value))
    with pytest.raises(TypeError):
        kt.parse_alphabet("g", max_frobs=3)
