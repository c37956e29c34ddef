"""DDS security with the wheels we install (README "Across hosts", Security): a node told to enforce security
never runs insecure. The Fast DDS wheel has no security plugins, so it refuses to start at all; the day it has
them, this test fails and the README's claim and this test must become the real one (a node without
credentials cannot join an enclave's graph)."""
import importlib.util
from pathlib import Path

CHECK = Path(__file__).resolve().parent.parent / "tools" / "check_dds_security.py"


def _check():
    spec = importlib.util.spec_from_file_location("check_dds_security", CHECK)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_enforced_security_fails_closed(tmp_path, ros):
    check = _check()
    for strategy in ("Enforce", "Permissive"):  # an enclave is found: both apply it
        r = check.try_secure_node(check.placeholder_keystore(str(tmp_path / strategy)), strategy)
        out = r.stdout + r.stderr
        assert r.returncode != 0 and "NODE STARTED" not in out, out
        assert "doesn't have the security libraries" in out, out  # what the README says
    # Enforce without any keystore: refused too (rcl), never a silent fallback.
    r = check.try_secure_node(str(tmp_path / "missing"))
    assert r.returncode != 0 and "does not exist" in r.stderr, r.stderr
