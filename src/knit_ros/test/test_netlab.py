"""netlab's pure parts: the RTPS port formula users open in their firewall, unique names per lab."""
from knit_ros import netlab


def test_dds_ports_follow_the_rtps_default_mapping():
    ports = netlab.dds_ports(0, participants=2)
    assert ports == [7400, 7410, 7411, 7412, 7413, 7000, 7001]
    d17 = netlab.dds_ports(17)
    assert d17 == [11650] + list(range(11660, 11680)) + list(range(7000, 7010))  # the README's example


def test_labs_have_unique_short_names():
    a, b = netlab.Lab(), netlab.Lab()
    assert set(a.ns.values()).isdisjoint(b.ns.values()) and set(a.dev.values()).isdisjoint(b.dev.values())
    assert all(len(d) <= 15 for d in a.dev.values())  # IFNAMSIZ
    assert a.addr == {"a": "10.231.0.1", "b": "10.231.0.2"}
