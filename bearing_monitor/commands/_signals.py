"""Signal handling shared by the long-running commands (record, play)."""

from __future__ import annotations

import signal


def stop_on_signals() -> dict[str, bool]:
    """Make SIGINT and SIGTERM set ``flag['flag']`` instead of raising.

    record and play must close their bag or hand over the last samples on
    either signal, so they poll the flag rather than unwind from a
    KeyboardInterrupt in the middle of a write.
    """
    stop = {'flag': False}

    def _stop(signum, frame) -> None:  # noqa: ARG001 (signal handler signature)
        stop['flag'] = True

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    return stop
