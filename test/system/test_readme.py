"""README.md's example block runs on a fresh clone, without ../shared (issue 11 item 7).

The block between ``<!-- examples -->`` and the end of its code fence is run as
a user pastes it, with ``bash -e`` at the root of a copy of the repository
(the sample bags, configs and package; ``.venv`` linked to this one), on this
test's private ROS domain.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess

import pytest
from support import REPO, readme_block


def _examples() -> str:
    block = readme_block('examples')
    assert block is not None, 'README.md lost its <!-- examples --> block'
    return block


@pytest.mark.timeout(400)
def test_readme_examples_run_on_a_clone(tmp_path: pathlib.Path, ros_domain: int) -> None:
    clone = tmp_path / 'clone'
    clone.mkdir()
    for name in ('bags', 'config', 'launch'):
        shutil.copytree(REPO / name, clone / name)
    (clone / '.venv').symlink_to(REPO / '.venv')
    script = _examples()
    assert '../shared' not in script
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    run = subprocess.run(['bash', '-e', '-c', script], cwd=clone, env=env,
                         capture_output=True, text=True, timeout=380)
    assert run.returncode == 0, (run.stdout + run.stderr)[-4000:]
    objects = [json.loads(line) for line in run.stdout.splitlines()
               if line.startswith('{') and line.endswith('}')]
    faults = [o.get('fault') for o in objects if 'fault' in o and 'channels' in o]
    # paper_outer_race and the recorded live rig: outer race; nothing else was analysed as JSON
    assert faults == ['outer_race', 'outer_race'], faults
    assert (clone / 'out' / 'paper' / 'summary.json').is_file()
    assert (clone / 'out' / 'inner_race' / 'envelope_spectrum.png').stat().st_size > 1000
    trend = next(o for o in objects if 'snapshots' in o)
    assert set(trend['bearings']) == {'front', 'rear'}
    life = objects[-1]
    assert life['onset_s'] is not None and life['onset_s'] < life['failure_s']
    assert 'inner race fault' in run.stdout or 'inner_race' in run.stdout
