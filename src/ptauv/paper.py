"""Constants of the paper (Actuators 2023, 12(4), 171) that are not a block's own default.

Block defaults (the vehicle of Tables 1–2, the faults, the disturbance of eq 58, the spiral of
eq 57, the gains of Cases 1 and 2) are written once, on their blocks; this module names the
other numbers the reproduction needs, each with its source.
"""

from __future__ import annotations

import math

PAPER_ETA0_IC1: tuple[float, ...] = (0.5, 1.5, -0.05, math.pi / 18, math.pi / 9)
"""Initial state 1 (eq 59) [m, m, m, rad, rad]; the default initial state of a scenario."""

PAPER_ETA0_IC2: tuple[float, ...] = (1.6, 0.7, -0.01, math.pi / 6, math.pi / 6)
"""Initial state 2 (eq 59) [m, m, m, rad, rad]."""

PAPER_TAU_MAX: tuple[float, ...] = (50.0, 100.0, 100.0, 50.0, 50.0)
"""Per-DOF actuator limits of section 4 [N, N, N, N·m, N·m]."""

PAPER_T_C0 = 2.0
"""The observer's predefined time T_c0 [s] (SPEC 6: assumed). Observers without their own
predefined time are scored over the same window (t ≥ T_c0)."""

PAPER_T_C = (15.0, 20.0)
"""The two predefined times T_c of the paper's study [s] (Case 2: T_c1 = T_c/√2)."""

PAPER_THEOREM4_V2 = 0.038
"""The residual bound on V2 the paper states for Theorem 4 (eq 56); the formula gives 2.774."""

PAPER_P1 = 7.0 / 13.0
"""The exponent p1 of Cases 1 and 2 (and of the observer, SPEC 6/8: assumed)."""
