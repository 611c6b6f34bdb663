"""The control layer: predefined-time building blocks, the controller, observer and auxiliary
system interfaces (:mod:`.base`), and the built-in blocks (``controllers/``, ``observers/``,
``auxiliary/``: one module each, found by :mod:`ptauv.registry`)."""

from .base import AuxSystem, Controller, Gain, Logged, Observer
from .controllers.backstepping import PTBackstepping
from .controllers.bl_smc import BoundaryLayerSMC
from .controllers.linear import LinearStateFeedback
from .controllers.nftsmc import NonsingularFastTerminalSMC
from .controllers.none import NoController
from .controllers.pd import ComputedTorquePD
from .controllers.pid import ComputedTorquePID
from .controllers.smc import PTSlidingMode
from .controllers.stsmc import SuperTwistingSMC
from .observers.levant import LevantObserver
from .observers.ndo import NDObserver
from .observers.none import NoObserver
from .observers.paper import PaperObserver
from .observers.ptsmo import PTSMObserver
from .signals import Signals

__all__ = ["AuxSystem", "Controller", "Gain", "Logged", "Observer", "Signals",
           "ComputedTorquePD", "PTBackstepping", "ComputedTorquePID", "BoundaryLayerSMC",
           "NonsingularFastTerminalSMC", "SuperTwistingSMC", "LinearStateFeedback",
           "NoController", "PTSlidingMode",
           "LevantObserver", "NDObserver", "NoObserver", "PaperObserver", "PTSMObserver"]
