"""Recording files in, :class:`~bearing_monitor.core.diagnosis.recording.Recording` out.

:func:`bearing_monitor.io.recording.load_recording` dispatches on the path to
one reader per format (:mod:`~bearing_monitor.io.text`, :mod:`~bearing_monitor.io.wav`,
:mod:`~bearing_monitor.io.numpy_files`, :mod:`~bearing_monitor.io.mat`; bag folders
go to :mod:`bearing_monitor.bag.stream`). Every reader opens its file through
:func:`bearing_monitor.io.files.open_regular` and holds it to the limits of
:mod:`bearing_monitor.io.limits`; a bad file gives one
:class:`~bearing_monitor.errors.InputError` line naming the file and the problem
(docs/readers.md).
"""
