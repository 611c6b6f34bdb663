"""``python -m ptauv.cli``: the ptauv command. The working folder is taken off ``sys.path``
first, as by ``python -m ptauv`` (:mod:`ptauv.__main__`); here the ``ptauv.cli`` package has
already been imported by then (prefer ``ptauv`` or ``python -m ptauv``)."""

import sys

if __name__ == "__main__":
    from ..isolation import child_path

    sys.path[:] = child_path()
    from . import console

    console()
