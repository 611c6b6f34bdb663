"""Adapters to other tools' interfaces (shell layer: each module imports its optional
dependency and is imported by nobody in the core). :mod:`.python_control`: plants, the
discrete controller and the reference as python-control input/output systems
(``pip install 'ptauv[control]'``)."""
