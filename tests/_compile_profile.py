"""Where the suite's time goes: set ``PTAUV_TEST_PROFILE=FILE`` and every test appends one line
``nodeid<TAB>wall<TAB>trace_s<TAB>lower_s<TAB>compile_s<TAB>n_compiles<TAB>n_cache_hits`` to
FILE (JAX's own timing log messages, read at DEBUG level). A measuring tool, off by default."""

from __future__ import annotations

import logging
import os
import re
import time

import pytest

_PAT = re.compile(r"Finished (tracing|jaxpr to MLIR module conversion|XLA compilation) .* in "
                  r"([0-9.]+) sec")


class _Tally(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.DEBUG)
        self.reset()

    def reset(self) -> None:
        self.t = {"tracing": 0.0, "jaxpr to MLIR module conversion": 0.0, "XLA compilation": 0.0}
        self.n = 0
        self.hits = 0

    def emit(self, record: logging.LogRecord) -> None:
        msg = record.getMessage()
        m = _PAT.search(msg)
        if m:
            self.t[m.group(1)] += float(m.group(2))
            self.n += m.group(1) == "XLA compilation"
        elif "Persistent compilation cache hit" in msg:
            self.hits += 1


_TALLY = _Tally()
_OUT = os.environ.get("PTAUV_TEST_PROFILE", "")


def install() -> None:
    for name in ("jax._src.pjit", "jax._src.interpreters.pxla", "jax._src.compiler",
                 "jax._src.dispatch"):
        lg = logging.getLogger(name)
        lg.setLevel(logging.DEBUG)
        lg.addHandler(_TALLY)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):  # noqa: ANN001, ANN201
    _TALLY.reset()
    t0 = time.perf_counter()
    yield
    wall = time.perf_counter() - t0
    t = _TALLY.t
    with open(_OUT, "a") as f:
        f.write(f"{item.nodeid}\t{wall:.2f}\t{t['tracing']:.2f}\t"
                f"{t['jaxpr to MLIR module conversion']:.2f}\t{t['XLA compilation']:.2f}\t"
                f"{_TALLY.n}\t{_TALLY.hits}\n")
