"""Plain Float32MultiArray blocks (a third-party driver's, without our labels).

Issue 11 item 4b: with ``input_channel_names`` and ``input_sample_rate_hz`` the
envelope stage takes unlabelled sample arrays (interleaved or channel-major),
numbers them in arrival order and stamps them on receipt; the chain then
diagnoses them as it does labelled blocks.
"""

from __future__ import annotations

from types import SimpleNamespace as Obj

import numpy as np
import pytest
from support import sim_blocks

from bearing_monitor.core.stream.blocks import RigInfo
from bearing_monitor.errors import ConfigError, InputError
from bearing_monitor.stages.diagnosis import DiagnosisStage
from bearing_monitor.stages.envelope import EnvelopeSettings, EnvelopeStage


def _plain(data: np.ndarray, layout: str) -> Obj:
    values = data.T.ravel() if layout == 'interleaved' else data.ravel()
    return Obj(layout=Obj(dim=[], data_offset=0), data=values.astype(np.float32).tolist())


@pytest.mark.parametrize('layout', ['interleaved', 'channel_major'])
def test_plain_blocks_are_analysed_and_diagnosed(layout: str) -> None:
    blocks, rig, sim = sim_blocks(30, seed=4)
    names = tuple(sim.channel_names)
    env = EnvelopeStage(settings=EnvelopeSettings(
        input_channel_names=names, input_sample_rate_hz=sim.sample_rate_hz,
        input_layout=layout))
    diag = DiagnosisStage()
    diag.set_rig(RigInfo.from_dict(rig))
    windows = []
    for k, b in enumerate(blocks):
        block = env.plain_block(_plain(b.data, layout), stamp_ns=(k + 1) * 100_000_000)
        assert block.seq == k and block.channel_names == names
        np.testing.assert_allclose(block.data, b.data.astype(np.float32), rtol=0)
        windows += env.push(block, 0.0)
    assert len(windows) == 5              # 3 s, 1 s windows every 0.5 s
    for w in windows:
        out = diag.diagnose(w.analysis, window_seq=w.window.window_seq,
                            stamp_ns=w.window.stamp_ns, now=0.0)
    truth = sim.ground_truth()['bearings']['front']['fault_hz']
    front = out.decisions['front']
    assert front.fault == 'outer_race' and abs(front.frequency_hz - truth) < 0.005 * truth
    assert env.status(0.0).values['input'] == 'plain s1,s2,s3,s4 at 10000 Hz'


def test_plain_input_settings_and_blocks_are_checked() -> None:
    with pytest.raises(ConfigError, match='plain input needs both input_channel_names and '
                                          r'input_sample_rate_hz > 0 \(got \[\'a\'\] and 0 Hz'):
        EnvelopeSettings(input_channel_names=('a',))
    with pytest.raises(ConfigError, match='duplicate'):
        EnvelopeSettings(input_channel_names=('a', 'a'), input_sample_rate_hz=1000.0)
    env = EnvelopeStage(settings=EnvelopeSettings(input_channel_names=('x', 'y', 'z'),
                                                  input_sample_rate_hz=4000.0))
    with pytest.raises(InputError, match='bearing/accel: 400 values are not 3 channels'):
        env.plain_block(Obj(layout=Obj(dim=[], data_offset=0), data=[0.0] * 400), 0)
    with pytest.raises(InputError, match='plain_block needs input_channel_names'):
        EnvelopeStage().plain_block(Obj(layout=Obj(dim=[], data_offset=0), data=[0.0]), 0)
