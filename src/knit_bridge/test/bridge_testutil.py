"""Helpers shared by knit_bridge tests (a unique module name: every package's test dir has a conftest.py)."""
import subprocess
import sys
from pathlib import Path


def rerun_cli(*args, timeout=120, **kw) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name('rerun')
    return subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, **kw)
