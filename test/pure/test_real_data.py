"""The real recordings (../shared/data) through the real ``bearing-monitor analyze`` path.

Acceptance of issue 3: all 15 CWRU drive-end records (3003 and 3007 with
--rpm 1750) and every IMS channel. Records Smith & Randall (MSSP 2015) found
clearly diagnosable by envelope analysis must be right; the hard ones
(0.014 in outer race, ball faults, the 0.028 in inner race whose lines do
not sit on the 6205 frequencies) may abstain but never name a wrong kind
more than once; every IMS channel is healthy.
"""

import json

import pytest

from bearing_monitor import cli

TRUTH = {
    '107': 'inner_race', '171': 'inner_race', '211': 'inner_race', '3003': 'inner_race',
    '120': 'ball', '187': 'ball', '224': 'ball', '3007': 'ball',
    '132': 'outer_race', '199': 'outer_race', '236': 'outer_race', '146': 'outer_race',
    '248': 'outer_race', '159': 'outer_race', '260': 'outer_race',
}
#: diagnosable in the literature's sense and found by this method
CLEAR = {'107', '171', '211', '3007', '132', '236', '146', '248', '159', '260'}
#: not diagnosable by any method Smith & Randall tried (120, 0.007 in ball) or
#: "essentially not" (199, 0.014 in outer race @6): ../shared/data/README.md says a
#: good analysis answers "fault not identified" there, so `none` is right
NOT_DIAGNOSABLE = {'120', '199'}
IMS = {'2004.02.12.10.32.39': 4, '2003.10.22.12.06.24': 8}

_results: dict[str, dict] = {}


def analyze(capsys, *argv):
    code = cli.main(['analyze', *argv, '--json'])
    out = capsys.readouterr()
    assert code == 0, out.err
    return json.loads(out.out)


def cwru(capsys, shared_data, rec):
    if rec not in _results:
        extra = ['--rpm', '1750'] if rec in ('3003', '3007') else []
        _results[rec] = analyze(capsys, str(shared_data / 'cwru' / f'{rec}.mat'), *extra)
    return _results[rec]


@pytest.mark.timeout(60)
@pytest.mark.parametrize('rec', sorted(TRUTH))
def test_cwru_record(capsys, shared_data, rec):
    r = cwru(capsys, shared_data, rec)
    assert r['sensor_status'] == 'ok'
    assert r['channels']['DE']['preset'] == '6205'
    assert r['severity']['iso_zone'] in 'ABCD'
    if rec in CLEAR:
        assert r['fault'] == TRUTH[rec]
        assert r['confidence'] > 0.5
        f = {'outer_race': 3.5848, 'inner_race': 5.4152, 'ball': 2 * 2.3568}[TRUTH[rec]]
        expected = f * r['shaft_hz']
        # measured lines lie 0-2 % below the kinematic value (slip)
        assert 0.975 * expected < r['frequency_hz'] < 1.006 * expected
        assert len([e for e in r['evidence'] if e['prominence_db'] > 9.5]) >= 2
    else:
        assert r['fault'] in (TRUTH[rec], 'none')


@pytest.mark.timeout(120)
def test_cwru_tally_wrong_kind_at_most_once(capsys, shared_data):
    results = {rec: cwru(capsys, shared_data, rec)['fault'] for rec in TRUTH}
    named = sum(results[r] == TRUTH[r] for r in TRUTH)
    abstained_right = sum(results[r] == 'none' for r in NOT_DIAGNOSABLE)
    wrong_kind = sum(results[r] not in (TRUTH[r], 'none') for r in TRUTH)
    assert wrong_kind <= 1
    # Measured: 10 kinds named (the clear records) + `none` on 120 and 199 = 12 of 15
    # (issue 3 asks 12); 3003, 187 and 224 abstain (docs/analysis.md).
    assert named >= len(CLEAR)
    assert named + abstained_right >= 12


@pytest.mark.timeout(60)
@pytest.mark.parametrize('name', sorted(IMS))
def test_ims_every_channel_is_healthy(capsys, shared_data, name):
    r = analyze(capsys, str(shared_data / 'ims' / name), '--fs', '20000', '--rpm', '2000',
                '--bearing', 'ZA-2115')
    assert len(r['channels']) == IMS[name]
    assert r['fault'] == 'none' and r['confidence'] < 0.5
    for ch, e in r['channels'].items():
        assert e['sensor_status'] == 'ok', ch
        assert e['fault'] == 'none', ch
        assert max(e['scores'].values()) < 3.5, (ch, e['scores'])


@pytest.mark.timeout(60)
def test_ims_single_column_and_fan_end_channel(capsys, shared_data):
    r = analyze(capsys, str(shared_data / 'ims' / '2004.02.12.10.32.39'), '--fs', '20000',
                '--rpm', '2000', '--bearing', 'ZA-2115', '--channel', '2')
    assert list(r['channels']) == ['2'] and r['fault'] == 'none'
    fe = analyze(capsys, str(shared_data / 'cwru' / '132.mat'), '--channel', 'FE')
    assert list(fe['channels']) == ['FE'] and fe['channels']['FE']['preset'] == '6203'


@pytest.mark.timeout(120)
def test_streaming_windows_never_name_a_wrong_kind(shared_data):
    """1 s windows (the envelope node's view): a wrong kind on no window of any record."""
    import numpy as np

    from bearing_monitor.core.diagnosis.analysis import analyze_window
    from bearing_monitor.core.diagnosis.diagnose import diagnose
    from bearing_monitor.core.physics.bearing import bearing_preset
    from bearing_monitor.io.recording import load_recording

    g = bearing_preset('6205')
    right = {}
    for rec_id, truth in TRUTH.items():
        rec = load_recording(shared_data / 'cwru' / f'{rec_id}.mat', rpm=1750 if rec_id in
                             ('3003', '3007') else None)
        n = int(rec.fs_hz)
        calls = []
        for w in range(rec.data.shape[1] // n):
            wa = analyze_window(rec.data[:, w * n:(w + 1) * n], fs_hz=rec.fs_hz,
                                channel_names=rec.channel_names, units=rec.units)
            calls.append(diagnose(wa, bearing=g, shaft_hz=rec.shaft_hz).fault)
        assert set(calls) <= {truth, 'none'}, (rec_id, calls)
        right[rec_id] = np.mean([c == truth for c in calls])
    assert all(right[r] >= 0.8 for r in CLEAR), right


@pytest.mark.timeout(120)
def test_a_speed_error_names_no_wrong_kind(shared_data):
    """A held-out proxy: the shaft speed off by 0.5-1 % moves every comb, yet no record
    names a wrong kind, and the clear records stay right within 0.5 %."""
    from bearing_monitor.core.diagnosis.analysis import analyze_window
    from bearing_monitor.core.diagnosis.diagnose import diagnose
    from bearing_monitor.core.physics.bearing import bearing_preset
    from bearing_monitor.io.recording import load_recording

    g = bearing_preset('6205')
    analyses = {}
    for rec_id in TRUTH:
        rec = load_recording(shared_data / 'cwru' / f'{rec_id}.mat', rpm=1750 if rec_id in
                             ('3003', '3007') else None)
        analyses[rec_id] = (analyze_window(rec.data, fs_hz=rec.fs_hz,
                                           channel_names=rec.channel_names, units=rec.units),
                            rec.shaft_hz)
    for factor in (0.99, 0.995, 1.005, 1.01):
        calls = {r: diagnose(wa, bearing=g, shaft_hz=fr * factor).fault
                 for r, (wa, fr) in analyses.items()}
        assert all(calls[r] in (TRUTH[r], 'none') for r in TRUTH), (factor, calls)
        if factor in (0.995, 1.005):
            assert all(calls[r] == TRUTH[r] for r in CLEAR), (factor, calls)


@pytest.mark.timeout(60)
@pytest.mark.parametrize('layout', ['scattered', 'burst'])
def test_a_few_nan_samples_in_a_real_record_keep_its_diagnosis(capsys, tmp_path, shared_data,
                                                                layout):
    """CWRU 107 (inner race, 122,136 samples) with 10 NaN samples: they are cut out, the
    share reported, and the record keeps its inner-race call (issue 12: it lost it)."""
    import numpy as np
    import scipy.io

    x = scipy.io.loadmat(str(shared_data / 'cwru' / '107.mat'))['X107_DE_time'].ravel()
    assert x.size == 122136
    where = np.arange(5000, 115000, 11000) if layout == 'scattered' else np.arange(60000, 60010)
    x[where] = np.nan
    np.savez(tmp_path / '107_gaps.npz', data=x, fs_hz=12000.0, rpm=1797.0, units='g')
    clean = cwru(capsys, shared_data, '107')
    got = analyze(capsys, str(tmp_path / '107_gaps.npz'), '--bearing', '6205')
    assert got['fault'] == clean['fault'] == 'inner_race'
    assert got['sensor_status'] == 'ok'
    # the share of the samples analysed (whole segments: 121,500 of the 122,136)
    assert got['channels']['0']['excised_fraction'] == pytest.approx(10 / 121500)
    assert got['frequency_hz'] == pytest.approx(clean['frequency_hz'], abs=0.2)
