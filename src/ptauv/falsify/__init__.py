"""Worst-case search against the predefined-time claims through the differentiable simulator
(``ptauv falsify``; ``docs/falsify.md``)."""

from .driver import rescore, run_falsify, search
from .search import CMAES, Problem, objective
from .spec import Dim, Falsification, FalsifyError, falsify_from_dict, load_falsify

__all__ = ["CMAES", "Dim", "Falsification", "FalsifyError", "Problem", "falsify_from_dict",
           "load_falsify", "objective", "rescore", "run_falsify", "search"]
