"""Named phases of long work, so that faults can be injected where they hurt and a failure
reproduces (``tests/test_faults.py``; the figures are in ``docs/errors.md``).

ptauv calls :func:`reached` at the moments a sweep or a comparison could be killed with the
most to lose: ``chunk.start`` (a chunk about to be computed), ``chunk.computed`` (computed, not
yet written), ``file.tmp`` (a result file written to its temporary name, not yet renamed into
place), ``chunk.written``, ``table.write`` (the final table about to be written) and
``provenance.write``. Two environment variables, read at each call (both unset: the call does
nothing but read them):

- ``PTAUV_KILL_AT=PHASE:N`` — the process sends itself SIGKILL the N-th time (1-based) it
  reaches PHASE, as ``kill -9`` from outside would, with nothing flushed or cleaned up;
- ``PTAUV_PHASE_LOG=FILE`` — a line ``PHASE DETAIL`` is appended to FILE at every phase, so a
  test can count what was computed (and computed again after a resume).
"""

from __future__ import annotations

import os

KILL_ENV = "PTAUV_KILL_AT"
LOG_ENV = "PTAUV_PHASE_LOG"
PHASES = ("chunk.start", "chunk.computed", "file.tmp", "chunk.written", "table.write",
          "provenance.write")
_COUNTS: dict[str, int] = {}


def reached(phase: str, detail: str = "") -> None:
    """This process has reached ``phase`` (one of :data:`PHASES`; ``detail``: which chunk or
    file). Logs it and kills the process where the environment asks for it."""
    log, kill = os.environ.get(LOG_ENV), os.environ.get(KILL_ENV)
    if not log and not kill:
        return
    _COUNTS[phase] = _COUNTS.get(phase, 0) + 1
    if log:
        with open(log, "a") as f:
            f.write(f"{phase} {detail}\n")
    if kill:
        name, _, nth = kill.rpartition(":")
        if name == phase and nth.isdigit() and _COUNTS[phase] == int(nth):
            import signal

            os.kill(os.getpid(), signal.SIGKILL)
