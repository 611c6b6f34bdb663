"""Disturbance observers (registry kind ``observer``, SPEC section 6): one module each."""

from .levant import LevantObserver
from .ndo import NDObserver
from .none import NoObserver
from .paper import PaperObserver
from .ptsmo import PTSMObserver

__all__ = ["PaperObserver", "LevantObserver", "PTSMObserver", "NDObserver", "NoObserver"]
