"""Adapters to other tools' interfaces (shell layer: each module imports its optional
dependency and is imported by nobody in the core).

- :mod:`.python_control`: plants, the discrete controller and the reference as python-control
  input/output systems, with :mod:`.lqr` (the tracking-error LQR) and :mod:`.signals` (their
  signal names); ``pip install 'ptauv[control]'``.
- :mod:`.gymnasium_env`: Gymnasium environments, with :mod:`.gym_core` (the functional core),
  :mod:`.gym_policy` (ptauv controllers as policies) and :mod:`.render` (frames);
  ``pip install 'ptauv[gym]'``.
"""
