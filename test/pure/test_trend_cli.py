"""``bearing-monitor trend`` and ``health``: the real PRONOSTIA files, folders, bags, refusals."""

from __future__ import annotations

import json
import re
import shutil
import sqlite3

import numpy as np
import pytest
from numpy.testing import assert_allclose
from support import SHARED_DATA, sim_blocks, step_blocks

from bearing_monitor import cli
from bearing_monitor.bag.stream import write_stream_bag
from bearing_monitor.core.health.prior import load_prior
from bearing_monitor.core.health.tracker import LEVELS, TrackerConfig
from bearing_monitor.core.stream.blocks import RigInfo
from bearing_monitor.history.db import TrendHistory
from bearing_monitor.offline.trend import name_time_s, run_trend
from bearing_monitor.stages.health import HealthSettings, HealthStage

FEMTO = SHARED_DATA / 'femto'
CSV = FEMTO / 'csv' / 'Bearing1_1'
KEYS = {'onset_s', 'health', 'rul_s', 'rul_low_s', 'rul_high_s', 'level'}


def run(capsys, *args: str) -> tuple[int, str, str]:
    code = cli.main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def last_json(out: str) -> dict:
    return json.loads(out.strip().splitlines()[-1])


def check_contract(obj: dict) -> None:
    assert set(obj) == {'bearings', 'snapshots', 'span_s'}
    assert isinstance(obj['snapshots'], int) and isinstance(obj['span_s'], float)
    for entry in obj['bearings'].values():
        assert set(entry) == KEYS and entry['level'] in LEVELS
        assert isinstance(entry['health'], float)
        for k in KEYS - {'level', 'health'}:
            assert entry[k] is None or isinstance(entry[k], float)


def test_csv_folder_and_npz_agree_on_the_snapshots_they_share(capsys):
    csv = run_trend(CSV, rpm=1800.0)  # the files do not state the speed; the npz does
    npz = run_trend(FEMTO / 'Bearing1_1.npz')
    shared = np.intersect1d(csv.file_ids, npz.file_ids)
    assert shared.tolist() == [1, 7, 2803]
    a, b = csv.bearings['bearing'].table, npz.bearings['bearing'].table
    assert a.names == b.names and len(a.names) == 24
    for number in shared:
        i = int(np.flatnonzero(csv.file_ids == number)[0])
        j = int(np.flatnonzero(npz.file_ids == number)[0])
        assert a.t_s[i] == b.t_s[j]
        # every indicator, the fault-line levels at 1800 rpm included
        assert_allclose(a.values[i], b.values[j], rtol=1e-9, equal_nan=True)
    code, out, err = run(capsys, 'trend', str(CSV), '--rpm', '1800', '--json')
    assert code == 0 and 'trend: 12 snapshots read' in err
    obj = last_json(out)
    check_contract(obj)
    assert (obj['snapshots'], obj['span_s']) == (12, 28020.0)
    assert list(obj['bearings']) == ['bearing']
    code, out, _ = run(capsys, 'trend', str(FEMTO / 'Bearing1_1.npz'), '--json')
    obj = last_json(out)
    check_contract(obj)
    b = obj['bearings']['bearing']
    assert obj['snapshots'] == 468 and b['level'] == 'ERROR'
    assert 0.3 * obj['span_s'] < b['onset_s'] < obj['span_s']
    assert b['rul_low_s'] <= b['rul_s'] <= b['rul_high_s']


def test_text_report_and_geometry(capsys, tmp_path):
    code, out, err = run(capsys, 'trend', str(FEMTO / 'Bearing3_1.npz'), '--report',
                         str(tmp_path / 'rep'), '--geometry', '13,3.5e-3,25.6e-3')
    assert code == 0
    assert 'shared-layout npz, 86 snapshots over 1.42 h' in out
    assert 'bearing: WARN: health index' in out and 'horizontal.lowband_g moved' in out
    assert sorted(p.name for p in (tmp_path / 'rep').iterdir()) == [
        'health_bearing.png', 'indicators_bearing.png', 'rul_bearing.png']
    assert '3 figure(s)' in err
    code, _, err = run(capsys, 'trend', str(CSV), '--geometry', '13,3.5e-3')
    assert code == 2 and '--geometry must be n_balls,ball_diameter_m,pitch_diameter_m' in err
    code, _, err = run(capsys, 'trend', str(CSV), '--geometry', '13,30e-3,25.6e-3')
    assert code == 2 and 'ball_diameter_m must be smaller than pitch_diameter_m' in err


def ims_file(path, rows: int = 2048, columns: int = 4, seed: int = 0, gain: float = 1.0):
    rng = np.random.default_rng(seed)
    x = gain * 0.05 * rng.standard_normal((rows, columns))
    path.write_text('\n'.join('\t'.join(f'{v:.3f}' for v in r) for r in x) + '\n')


def test_a_folder_of_ims_text_files(capsys, tmp_path):
    d = tmp_path / 'ims'
    d.mkdir()
    for k in range(8):
        ims_file(d / f'2004.02.12.{10 + k // 6:02d}.{(k % 6) * 10:02d}.39', seed=k)
    assert name_time_s('2004.02.12.10.32.39') - name_time_s('2004.02.12.10.22.39') == 600.0
    code, out, _ = run(capsys, 'trend', str(d), '--bearing', 'ZA-2115', '--rpm', '2000',
                       '--json')
    assert code == 0
    obj = last_json(out)
    check_contract(obj)
    assert (obj['snapshots'], obj['span_s']) == (8, 4200.0)
    ims = run_trend(d)
    t = ims.bearings['bearing'].table
    assert t.names[0] == '0.rms_g' and len(t.names) == 4 * 12
    assert_allclose(t.column('0.rms_g'), 0.05, rtol=0.1)


@pytest.mark.parametrize(('files', 'match'), [
    ({'2004.02.12.10.32.39': {}, 'other.npy': None}, 'a folder mixing formats'),
    ({'2004.02.12.10.32.39': {}, '2004.02.12.10.42.39': {'columns': 3}},
     r"2004.02.12.10.42.39: 3 channels \('0', '1', '2'\)"),
    ({'2004.02.12.10.32.39': {}, '2004.02.12.10.42.39': {'rows': 1000}}, '1000 samples'),
    ({'2004.02.12.10.32.39': {}, '20040212T103239': {}}, 'duplicate snapshot'),
    ({'snapshot_a': {}, 'snapshot_b': {}}, 'cannot tell when this snapshot was taken'),
    ({'2004.02.12.10.32.39': {}, 'acc_00001.csv': None}, 'a folder mixing formats'),
])
def test_bad_folders_are_one_line(capsys, tmp_path, files, match):
    d = tmp_path / 'bad'
    d.mkdir()
    for name, opts in files.items():
        if opts is None and name.endswith('.npy'):
            np.save(d / name, np.zeros(10))
        elif opts is None:
            (d / name).write_text('9,0,0,0,0.1,0.2\n')
        else:
            ims_file(d / name, **opts)
    code, out, err = run(capsys, 'trend', str(d))
    assert code == 2 and out == ''
    assert len(err.strip().splitlines()) == 1 and err.startswith('bearing-monitor trend: ')
    assert re.search(match, err), err


def test_pronostia_files_out_of_order_and_a_bad_prior(capsys, tmp_path):
    d = tmp_path / 'b'
    d.mkdir()
    for name in ('acc_00001.csv', 'acc_00002.csv'):
        shutil.copy(CSV / name, d / name)
    shutil.copy(CSV / 'acc_00003.csv', d / 'acc_00000.csv')  # numbered first, recorded later
    code, _, err = run(capsys, 'trend', str(d))
    assert code == 2 and 'files out of time order' in err and 'acc_00001.csv' in err
    bad = tmp_path / 'prior.json'
    bad.write_text('{"format": "bearing_monitor.prognostics_prior/1", ')
    code, _, err = run(capsys, 'trend', str(CSV), '--prior', str(bad))
    assert code == 2 and f'{bad}: not valid JSON' in err and len(err.splitlines()) == 1
    code, _, err = run(capsys, 'trend', str(FEMTO / 'Bearing3_1.npz'), '--fit-prior',
                       str(FEMTO / 'Bearing1_2.npz'))
    assert code == 2 and 'fit_prior needs at least 2 runs to failure (got 1)' in err


def test_fit_prior_writes_and_uses_the_prior(capsys, tmp_path):
    out_prior = tmp_path / 'mine.json'
    code, out, err = run(capsys, 'trend', str(FEMTO / 'Bearing3_1.npz'), '--json',
                         '--fit-prior', str(FEMTO / 'Bearing1_2.npz'),
                         str(FEMTO / 'Bearing2_2.npz'), '--prior', str(out_prior))
    assert code == 0
    prior = load_prior(out_prior)
    assert prior.fitted_on == ('Bearing1_2.npz', 'Bearing2_2.npz') and prior.estimate == 'phm'
    assert f'prior fitted on 2 run(s) (Bearing1_2.npz, Bearing2_2.npz) -> {out_prior}' in err
    fitted = last_json(out)['bearings']['bearing']
    shipped = run_trend(FEMTO / 'Bearing3_1.npz').to_json_dict()['bearings']['bearing']
    assert fitted['onset_s'] == shipped['onset_s']  # the prior does not move the onset
    assert fitted['rul_s'] != shipped['rul_s']      # it moves the RUL


def test_a_bag_goes_through_the_health_stage(capsys, tmp_path):
    blocks, rig, _ = sim_blocks(250, front_defect='none')
    data = np.concatenate([b.data for b in blocks], axis=1)
    bag = write_stream_bag(tmp_path / 'bag', data, fs_hz=10000.0,
                           channel_names=('s1', 's2', 's3', 's4'), rig=rig)
    code, out, _ = run(capsys, 'trend', str(bag), '--json')
    assert code == 0
    obj = last_json(out)
    check_contract(obj)
    # a 1 s window every 10 s of stream time: rows at 1, 11, 21 s
    assert (obj['snapshots'], obj['span_s']) == (3, pytest.approx(20.0))
    assert set(obj['bearings']) == {'front', 'rear'}
    assert obj['bearings']['front']['level'] == 'OK'
    run_ = run_trend(bag)
    assert np.isfinite(run_.bearings['front'].table.column('s1.line_outer_race')).all()


def test_health_prints_and_plots_the_history(capsys, tmp_path):
    db = tmp_path / 'trend.db'
    stage = HealthStage(tracker=TrackerConfig(baseline_s=10.0, baseline_bin_s=1.0,
                                              smoothing_s=3.0, persist_s=3.0),
                        settings=HealthSettings(db_path=str(db), row_period_s=1.0,
                                                hardware_id='rig1'))
    stage.set_rig(RigInfo.from_dict({
        'shaft_hz': 25.0, 'bearings': {'front': {'preset': '6206', 'channels': ['s1', 's2']},
                                       'rear': {'preset': '6206', 'channels': ['s3', 's4']}}}))
    for b in step_blocks(30.0, step_at_s=15.0, gain=4.0):
        stage.push(b, 0.0)
    want = stage.latest['front'].state
    stage.close()
    code, out, _ = run(capsys, 'health', '--db', str(db), '--json', '--report',
                       str(tmp_path / 'rep'))
    assert code == 0
    obj = last_json(out)
    assert obj['schema_version'] == 1 and set(obj['bearings']) == {'rig1/front', 'rig1/rear'}
    front = obj['bearings']['rig1/front']
    assert front['rows'] == 30 and front['span_s'] == pytest.approx(29.0)
    assert front['level'] == 'ERROR' and front['health'] == pytest.approx(want.health_index)
    assert front['rul_s'] == pytest.approx(want.rul_s)
    assert front['onset_s'] == pytest.approx(want.onset_s - 0.9999)
    assert obj['bearings']['rig1/rear']['level'] == 'OK'
    assert len(list((tmp_path / 'rep').glob('*.png'))) == 6
    code, out, _ = run(capsys, 'health', '--db', str(db))
    assert code == 0 and 'rig1/front: 30 rows over 0.5 min, ERROR' in out
    assert 's1.lowband_g moved' in out


def test_health_refuses_what_it_cannot_read(capsys, tmp_path):
    code, _, err = run(capsys, 'health', '--db', str(tmp_path / 'none.db'))
    assert code == 2 and 'no such trend database' in err
    assert not (tmp_path / 'none.db').exists()
    junk = tmp_path / 'junk.db'
    junk.write_bytes(b'\x00garbage' * 512)
    code, _, err = run(capsys, 'health', '--db', str(junk))
    assert code == 2 and 'not an SQLite database' in err and len(err.splitlines()) == 1
    newer = tmp_path / 'newer.db'
    TrendHistory(newer).close()
    raw = sqlite3.connect(newer)
    raw.execute('PRAGMA user_version = 3')
    raw.close()
    code, _, err = run(capsys, 'health', '--db', str(newer))
    assert code == 2 and 'schema version 3 is newer' in err
