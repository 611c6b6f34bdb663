"""Disturbance observers: the interface (:mod:`.base`) and implementations (SPEC section 6)."""

from .base import NoObserver, Observer
from .paper import LevantObserver, NDObserver, PaperObserver, PTSMObserver

OBSERVERS: dict[str, type] = {
    "paper": PaperObserver,
    "levant": LevantObserver,
    "ptsmo": PTSMObserver,
    "ndo": NDObserver,
    "none": NoObserver,
}

__all__ = ["Observer", "NoObserver", "PaperObserver", "LevantObserver", "PTSMObserver",
           "NDObserver", "OBSERVERS"]
