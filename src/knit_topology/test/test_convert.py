"""Topology <-> message fields."""
import re
from pathlib import Path

import numpy as np
import pytest

import knit_topology as kt
from knit_topology import convert

MSG = Path(__file__).resolve().parents[2] / "knit_interfaces" / "msg" / "Topology.msg"
NODE_FILLS = {"header", "generation", "pattern_text"}
EXPECTED = {
    "source", "format", "gauge", "min_needle", "needle_count", "loop_row", "loop_needle", "loop_bed",
    "loop_kind", "loop_yarn", "loop_yarn_order", "loop_direction", "loop_final_needle", "loop_final_bed",
    "through_child", "through_parent", "row_racking", "row_direction", "row_yarn", "row_source_line",
    "transfer_row", "transfer_from_bed", "transfer_from_needle", "transfer_to_bed", "transfer_to_needle",
    "transfer_loop_count", "transfer_loops", "unconsumed",
}
DTYPES = {"int32": np.int32, "uint32": np.uint32, "uint8": np.uint8, "int8": np.int8, "float64": np.float64}


def msg_fields():
    """(name, type) of Topology.msg fields, when the interface package is in the checkout."""
    out = {}
    if MSG.is_file():
        for line in MSG.read_text().splitlines():
            m = re.match(r"^\s*([\w/]+(?:\[\])?)\s+(\w+)\s*(?:#.*)?$", line)
            if m:
                out[m.group(2)] = m.group(1)
    return out


def test_field_names_match_message():
    f = convert.to_fields(kt.load_named("cable"))
    assert set(f) == EXPECTED
    declared = msg_fields()
    if declared:
        assert set(declared) - NODE_FILLS == set(f)
        for name, typ in declared.items():
            if typ.endswith("[]"):
                assert f[name].dtype == DTYPES[typ[:-2]], name


def test_values_of_a_small_pattern():
    t = kt.parse_alphabet("gv\ngg")
    f = convert.to_fields(t)
    assert f["loop_kind"].tolist() == [0, 1, 0, 0]
    assert f["loop_direction"].tolist() == [1, 1, -1, -1]
    # row 1 runs leftward: needle 1 first (through the tuck), then needle 0
    assert list(zip(f["through_child"].tolist(), f["through_parent"].tolist())) == [(2, 1), (3, 0)]
    assert f["loop_needle"].tolist() == [0, 1, 1, 0]
    assert (f["needle_count"], f["min_needle"], f["format"]) == (2, 0, "alphabet")
    assert f["unconsumed"].tolist() == [2, 3]


@pytest.mark.parametrize("name", kt.named_tyings() + [n + ".k" for n in kt.named_tyings("knitout")])
def test_round_trip(name):
    t = kt.load_named(name)
    f = convert.to_fields(t)
    back = convert.from_fields(f)
    assert back == t  # dataclass equality: every loop, row, transfer (incl. racking), held stack
    g = convert.to_fields(back)
    assert all(np.array_equal(f[k], g[k]) for k in convert.ARRAYS)


def test_from_fields_accepts_message_like_objects():
    class Msg:
        pass

    m = Msg()
    for k, v in convert.to_fields(kt.load_named("tuck")).items():
        setattr(m, k, v.tolist() if isinstance(v, np.ndarray) else v)
    assert convert.from_fields(m) == kt.load_named("tuck")


def test_from_fields_rejects_inconsistent_arrays():
    f = convert.to_fields(kt.load_named("jersey"))
    f["loop_bed"] = f["loop_bed"][:-1]
    with pytest.raises(ValueError):
        convert.from_fields(f)
