"""colcon (from PyPI, pinned in requirements.txt) builds the package as ros.ament_python.

A copy of the repository goes to ``src/bearing_monitor`` of a temporary
workspace; ``colcon build`` installs it, and a node starts from
``install/bearing_monitor/lib/bearing_monitor`` importing the installed copy.
"""

from __future__ import annotations

import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

import pytest
from support import REPO

BIN = pathlib.Path(sys.executable).parent
COLCON = str(BIN / 'colcon')

def _copy_repo(dst: pathlib.Path) -> None:
    keep = ['bearing_monitor', 'config', 'resource', 'package.xml', 'setup.py', 'setup.cfg']
    dst.mkdir(parents=True)
    for name in keep:
        src = REPO / name
        if src.is_dir():
            shutil.copytree(src, dst / name, ignore=shutil.ignore_patterns('__pycache__'))
        else:
            shutil.copy2(src, dst / name)


@pytest.fixture(scope='module')
def workspace(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    ws = tmp_path_factory.mktemp('colcon_ws')
    _copy_repo(ws / 'src' / 'bearing_monitor')
    env = dict(os.environ, PATH=f'{BIN}{os.pathsep}{os.environ.get("PATH", "")}')
    build = subprocess.run([COLCON, 'build', '--event-handlers', 'console_direct-'], cwd=ws,
                           env=env, capture_output=True, text=True, timeout=240)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    return ws


@pytest.mark.timeout(120)
def test_colcon_lists_the_package_as_ament_python(workspace: pathlib.Path) -> None:
    out = subprocess.run([COLCON, 'list'], cwd=workspace, capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ['bearing_monitor', 'src/bearing_monitor', '(ros.ament_python)']


@pytest.mark.timeout(120)
def test_install_tree_has_nodes_configs_and_marker(workspace: pathlib.Path) -> None:
    prefix = workspace / 'install' / 'bearing_monitor'
    lib = prefix / 'lib' / 'bearing_monitor'
    assert sorted(p.name for p in lib.iterdir()) == [
        'bearing-monitor', 'diagnosis_node', 'envelope_node', 'monitor', 'simulator_node']
    share = prefix / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'bearing_monitor').is_file()
    assert (share / 'bearing_monitor' / 'package.xml').is_file()
    configs = {p.name for p in (share / 'bearing_monitor' / 'config').iterdir()}
    assert {'simulator.yaml', 'envelope.yaml', 'diagnosis.yaml', 'paper_rig.yaml',
            'cwru_rig.yaml'} <= configs


@pytest.mark.timeout(120)
def test_node_starts_from_install(workspace: pathlib.Path, ros_domain: int) -> None:
    prefix = workspace / 'install' / 'bearing_monitor'
    site = next(prefix.glob('lib/python3*/site-packages'))
    env = dict(os.environ, PYTHONPATH=f'{site}{os.pathsep}{os.environ.get("PYTHONPATH", "")}',
               PYTHONUNBUFFERED='1')
    where = subprocess.run([sys.executable, '-c', 'import bearing_monitor; '
                            'print(bearing_monitor.__file__)'], env=env, capture_output=True,
                           text=True, timeout=60, cwd=workspace)
    assert where.stdout.strip().startswith(str(site)), where.stdout + where.stderr
    exe = prefix / 'lib' / 'bearing_monitor' / 'simulator_node'
    config = prefix / 'share' / 'bearing_monitor' / 'config' / 'paper_rig.yaml'
    proc = subprocess.Popen([str(exe), '--ros-args', '--params-file', str(config),
                             '-p', 'max_blocks:=3'], env=env, cwd=workspace,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = ''
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and 'streaming' not in line:
            line = proc.stdout.readline()
            if not line and proc.poll() is not None:
                break
        assert 'streaming 4 channels at 10000 Hz' in line, line
    finally:
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=20)
    assert rc == 0
