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

PAPER_T_C0 = 2.0
"""The paper's observer settling time T_c0 [s] (SPEC section 6, assumed)."""


def error_window_start(observer: object) -> float:
    """Start [s] of the window where observer errors are measured: the observer's own T_c0
    (paper, levant) or, for observers without one, the paper's T_c0 = 2 s, so that all
    observers are compared over the same window."""
    return float(getattr(observer, "T_c0", PAPER_T_C0))


__all__ = ["error_window_start", "PAPER_T_C0", "Observer", "NoObserver", "PaperObserver",
           "LevantObserver", "PTSMObserver", "NDObserver", "OBSERVERS"]
