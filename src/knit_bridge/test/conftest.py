"""knit_bridge test set-up: find the built interfaces and this package without a sourced shell,
keep Rerun analytics off (private config dir with analytics disabled) and discovery on loopback."""
import itertools
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
PKG = HERE.parent
ROOT = PKG.parents[1]
_extra = [str(PKG), str(HERE)]
_site = (ROOT / 'ros_ws' / 'install' / 'knit_interfaces' / 'lib'
         / f'python{sys.version_info.major}.{sys.version_info.minor}' / 'site-packages')
if _site.is_dir():
    _extra.append(str(_site))
for p in reversed(_extra):
    if p not in sys.path:
        sys.path.insert(0, p)
# subprocesses started by the tests inherit the same view
os.environ['PYTHONPATH'] = os.pathsep.join(
    _extra + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p])
# the rmw finds message type support libraries via LD_LIBRARY_PATH, read at process start
if not any(Path(p, 'share', 'knit_interfaces').is_dir()
           for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p):
    pytest.exit('knit_bridge tests need the built interfaces: source ros_ws/install/setup.bash first',
                returncode=4)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ['RERUN_ANALYTICS'] = '0'
_cfg = Path(tempfile.mkdtemp(prefix='knit_bridge_rerun_cfg_'))
(_cfg / 'rerun').mkdir()
(_cfg / 'rerun' / 'analytics.json').write_text(json.dumps(
    {'analytics_enabled': False, 'analytics_id': '00000000000000000000000000000000', 'metadata': {},
     'config_file_path': str(_cfg / 'rerun' / 'analytics.json'),
     'data_dir_path': str(_cfg / 'rerun' / 'analytics')}))
os.environ['XDG_CONFIG_HOME'] = str(_cfg)
os.environ['XDG_DATA_HOME'] = str(_cfg)

_ids = itertools.count()


@pytest.fixture
def domain_id():
    """A ROS domain id of our own for this test (set in os.environ for in-process rclpy too)."""
    d = 20 + (os.getpid() * 7 + next(_ids)) % 80
    old = os.environ.get('ROS_DOMAIN_ID')
    os.environ['ROS_DOMAIN_ID'] = str(d)
    yield d
    if old is None:
        os.environ.pop('ROS_DOMAIN_ID', None)
    else:
        os.environ['ROS_DOMAIN_ID'] = old


from bridge_testutil import rerun_cli  # noqa: E402,F401  (kept importable from here)
