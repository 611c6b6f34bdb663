import os

os.environ.setdefault("PTAUV_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".cache",
                                                      "jax-tests"))

import ptauv  # noqa: E402,F401  (enables x64 before any array exists)
