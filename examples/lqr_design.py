"""An LQR for the paper's vehicle, designed with python-control on the tracking-error dynamics
linearised along the reference, and shipped as ptauv's ``linear`` controller block.

A point on the paper's spiral (eq 57) is no equilibrium of [η, ν]: the vehicle moves. It is an
equilibrium of the tracking error [e; ė] (e = η − η_d, ė = J(η)ν − η̇_d) once the input carries
the reference's feed-forward τ_ff (the inverse dynamics along the reference), so the design
linearises the error dynamics there (exact JAX Jacobians; python-control's own finite-difference
``control.linearize`` agrees), picks Q and R by Bryson's rule and calls ``control.lqr``. The
result, τ_c = τ_ff − K [e; ė] − F_r, is ``kind = "linear"`` (its default gains are this design)
and runs in ``ptauv compare`` next to the predefined-time controllers
(``examples/compare_lqr.toml``).

Run:  python examples/lqr_design.py            (needs pip install 'ptauv[control]')
"""

from __future__ import annotations

import math

import control
import numpy as np

import ptauv
from ptauv.interop.python_control import (
                                          lqr_controller,
                                          tracking_error_jacobian,
                                          tracking_error_system,
)

scn = ptauv.Scenario()  # the paper's vehicle and Case 1 reference
n = 5

# Bryson's rule: Q = diag(1/e_max²), R = diag(1/u_max²) (acceptable error 0.1 m or rad,
# 0.2 m/s or rad/s; the input up to the paper's actuator limits)
e_max, de_max = np.full(n, 0.1), np.full(n, 0.2)
Q = np.diag(np.r_[1 / e_max**2, 1 / de_max**2])
R = np.diag(1 / np.asarray(ptauv.PAPER_TAU_MAX) ** 2)

A, B = tracking_error_jacobian(scn, t=0.0)  # exact, at the design point t = 0
lin = control.linearize(tracking_error_system(scn), np.zeros(2 * n), np.zeros(n), t=0.0)
print(f"control.linearize (forward differences) vs exact: max |ΔA| = "
      f"{np.abs(lin.A - A).max():.1e} of max |A| = {np.abs(A).max():.2f}, "
      f"max |ΔB| = {np.abs(lin.B - B).max():.1e}")

lqr, poles = lqr_controller(scn, Q, R, t=0.0)
K = np.hstack([np.asarray(lqr.kp), np.asarray(lqr.kd)])
np.set_printoptions(precision=4, suppress=True, linewidth=120)
print("K = [K_p K_d] (rows: τ; columns: e, ė):")
print(K)
print("closed-loop eigenvalues at the design point:", np.sort(poles.real))

# the reference moves, so the linearisation varies along it: check the frozen-time closed loop
# A(t) − B(t) K over one revolution of the spiral (2π/ω = 62.8 s)
worst = max(np.linalg.eigvals(a - b @ K).real.max()
            for a, b in (tracking_error_jacobian(scn, t)
                         for t in np.linspace(0, 2 * math.pi / 0.1, 64)))
print(f"largest real part of A(t) − B(t) K over one revolution: {worst:.3f} 1/s")

default = ptauv.LinearStateFeedback()
print("the block's default gains are this design (to 6 significant digits):",
      np.allclose(np.asarray(default.kp), lqr.kp, rtol=1e-5, atol=1e-9)
      and np.allclose(np.asarray(default.kd), lqr.kd, rtol=1e-5, atol=1e-9))
