"""``python -m ptauv.cli``: the ptauv command (the working folder is taken off ``sys.path``
first, as by ``python -m ptauv``: see :mod:`ptauv.__main__` and :mod:`ptauv.isolation`)."""

import os
import sys

if __name__ == "__main__":
    _cwd = os.path.realpath(os.getcwd())
    sys.path[:] = [p for p in sys.path if p not in ("", ".") and os.path.realpath(p) != _cwd]
    from . import console

    console()
