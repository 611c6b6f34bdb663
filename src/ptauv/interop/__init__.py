"""Adapters to other tools' interfaces (shell layer: each module imports its optional
dependency and is imported by nobody in the core). :mod:`.python_control`: plants, the
discrete controller and the reference as python-control input/output systems
(``pip install 'ptauv[control]'``); :mod:`.gymnasium_env` (with :mod:`.gym_core`, the
functional core, and :mod:`.render`, its frames): Gymnasium environments
(``pip install 'ptauv[gym]'``)."""
