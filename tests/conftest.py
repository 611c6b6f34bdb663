import os

os.environ.setdefault("PTAUV_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".cache",
                                                      "jax-tests"))

# the CLI pins single runs to one core; keep the test process (and the LocalClusters it starts)
# free to use every core (the pinning itself is tested in a subprocess)
os.environ.setdefault("PTAUV_PIN", "0")

import ptauv  # noqa: E402,F401  (enables x64 before any array exists)

ptauv.enable_compilation_cache()  # the tests' own cache (PTAUV_CACHE_DIR above)
# the compiler flags the ptauv command uses (half the compile time; same results)
from ptauv.jax_config import use_fast_compile_flags  # noqa: E402

assert use_fast_compile_flags() or os.environ.get("PTAUV_XLA_DEFAULTS") == "1"

if os.environ.get("PTAUV_TEST_PROFILE"):  # where the suite's time goes (tests/_compile_profile.py)
    import _compile_profile as _profile  # noqa: E402

    _profile.install()
    pytest_runtest_protocol = _profile.pytest_runtest_protocol
