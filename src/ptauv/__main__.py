"""``python -m ptauv``: the ptauv command.

``python -m`` puts the working folder first on this process's ``sys.path`` (Python's own rule;
``python -P -m ptauv`` does not). It is taken off here, first thing and with nothing imported
but what the interpreter already holds, so that neither this process's later imports nor the
processes it starts (:mod:`ptauv.isolation`) reach it. What Python imported before this line
(``runpy`` and ``ptauv/__init__``) is Python's rule: ``-P`` is the only guard for those.
"""

import os
import sys

if __name__ == "__main__":
    _cwd = os.path.realpath(os.getcwd())
    sys.path[:] = [p for p in sys.path if p not in ("", ".") and os.path.realpath(p) != _cwd]
    from .cli import console

    console()
