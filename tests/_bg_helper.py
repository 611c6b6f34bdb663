"""A function for tests/test_background.py that a helper process imports (tests/ is on the
helpers' sys.path, as on pytest's): it ends the helper abruptly, and works in the parent."""

import os


def die_unless_in(parent_pid: int, path: str) -> None:
    if os.getpid() != parent_pid:
        os._exit(1)  # a helper killed mid-call (as by the OOM killer)
    with open(path, "w") as f:
        f.write("here")
