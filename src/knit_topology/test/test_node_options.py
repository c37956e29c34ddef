"""The pattern node's options as parameters and its one-message warning report (pure, a duck-typed node)."""
import knit_topology as kt
from knit_topology import node_options


class FakeNode:
    def __init__(self, **overrides):
        self.params, self.overrides = {}, overrides

    def has_parameter(self, name):
        return name in self.params

    def declare_parameter(self, name, value):
        self.params[name] = self.overrides.get(name, value)

    def get_parameter(self, name):
        return type("P", (), {"value": self.params[name]})()


def test_declare_and_read_every_budget_and_the_machine():
    node = FakeNode(machine="kniterate", max_loops=10)
    node_options.declare(node)
    assert set(node.params) == {"pattern_file", "tying", "poll_period", "machine", "empty_transfer"} | set(
        kt.DEFAULT_LIMITS)
    opts = node_options.read(node)
    assert opts["machine"] == "kniterate" and opts["max_loops"] == 10 and opts["max_stack"] == 64
    assert kt.parse_alphabet("gg\ngg", **{**opts, "max_loops": 100}).profile == "kniterate"


def test_warning_report_lists_every_warning_in_one_message():
    t = kt.parse(";!knitout-2\n;;Carriers: 1\nin 1\nknit + f0 1\nxfer f3 b3\nxfer f4 b4\nx-odd\n", source="p.k")
    code, text, line, col = node_options.warning_report(t, 7)
    assert (code, line, col) == ("pattern_warnings", 5, 1)
    assert text.startswith("topology 7: 2 warning(s): p.k:5:1: warning: transfer from empty needle f3")
    assert "2 times" in text and "p.k:7:1: warning: extension 'x-odd'" in text
    assert node_options.warning_report(kt.parse_alphabet("gg"), 1) is None


def test_summary_and_load_replies():
    from knit_topology.errors import PatternError
    from knit_topology.live import Outcome, reply
    t = kt.parse_alphabet("gg\ngg")
    assert node_options.summary(t, 3, "a.knit") == \
        f"topology 3: {len(t.loops)} loops, 2 rows from a.knit (machine {t.profile}, 0 warnings)"
    assert reply(Outcome(True, t, None), None) == (True, "ok")
    bad = PatternError("bad row")
    assert reply(Outcome(False, None, bad), None) == (False, str(bad))
    assert reply(None, RuntimeError("boom")) == (False, "boom")
    assert reply(None, None) == (False, "superseded by a newer pattern before it was published")
