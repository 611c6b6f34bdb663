"""An LQR on the tracking-error dynamics linearised along the reference, as python-control
systems and a :class:`~ptauv.control.controllers.linear.LinearStateFeedback` block
(``docs/python_control.md``; re-exported by :mod:`.python_control`)."""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ..blocks import ParameterError
from ..control.controllers.linear import LinearStateFeedback
from ..model.plant import tracking_error_rate
from ..sim.scenario import Scenario
from .signals import force_names, require_control


def _error_names(scn: Scenario) -> list[str]:
    dofs = type(scn.vehicle).dof_names
    return [f"e_{d}" for d in dofs] + [f"de_{d}" for d in dofs]


@jax.jit
def _error_rate(scn: Scenario, t: Any, x: Any, u: Any) -> Any:
    ref = scn.vehicle.lift_reference(scn.reference(t), scn.reference)
    return tracking_error_rate(scn.control_model(), ref, x, u)


def tracking_error_system(scn: Scenario, *, name: str = "tracking_error") -> Any:
    """The tracking-error dynamics of the controller's model along the scenario's reference as
    a continuous, time-varying ``control.NonlinearIOSystem``: states [e; ė] (``e_*``, ``de_*``;
    e = η − η_d, ė = J(η)ν − η̇_d, η frame), inputs δτ (``dtau_*``) with τ = τ_ff + δτ
    (:func:`ptauv.model.plant.tracking_error_rate`), outputs the states. [e; ė] = 0, δτ = 0 is
    its equilibrium at every t, so ``control.linearize(sys, 0, 0, t=t)`` is meaningful."""
    ct = require_control()
    names = _error_names(scn)
    return ct.nlsys(lambda t, x, u, params: np.asarray(_error_rate(
        scn, jnp.asarray(float(t)), jnp.asarray(x, dtype=float), jnp.asarray(u, dtype=float))),
        lambda t, x, u, params: x, inputs=force_names(scn, "dtau"), outputs=names, states=names,
        dt=0, name=name)


def tracking_error_jacobian(scn: Scenario, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of :func:`tracking_error_system` at [e; ė] = 0, δτ = 0 and time t [s], exact."""
    n = type(scn.vehicle).n_dof()
    A, B = jax.jacfwd(lambda a, b: _error_rate(scn, jnp.asarray(float(t)), a, b),
                      argnums=(0, 1))(jnp.zeros(2 * n), jnp.zeros(n))
    return np.asarray(A), np.asarray(B)


def _weight(name: str, W: Any, size: int, kind: str, ok: Any) -> np.ndarray:
    try:
        M = np.asarray(W, dtype=float)
    except (TypeError, ValueError):
        M = None
    allowed = f"a symmetric, {kind} {size} × {size} matrix of finite values"
    if M is None or M.shape != (size, size) or not np.all(np.isfinite(M)) \
            or not np.allclose(M, M.T, rtol=1e-12, atol=0.0) \
            or not np.all(ok(np.linalg.eigvalsh((M + M.T) / 2))):
        raise ParameterError(name, W if M is None or M.shape != (size, size)
                             else "the matrix given", allowed)
    return M


def lqr_controller(scn: Scenario, Q: Any, R: Any, t: float = 0.0
                   ) -> tuple[LinearStateFeedback, np.ndarray]:
    """``control.lqr`` on the tracking-error dynamics linearised at time t [s]
    (:func:`tracking_error_jacobian`; Q on [e; ė], R on δτ): the gain as a
    :class:`~ptauv.control.controllers.linear.LinearStateFeedback` block (K = [K_p K_d]) and
    the closed-loop eigenvalues of the design point."""
    ct = require_control()
    A, B = tracking_error_jacobian(scn, t)
    n = B.shape[1]
    Q = _weight("Q", Q, 2 * n, "positive semi-definite", lambda w: w >= -1e-12)
    R = _weight("R", R, n, "positive definite", lambda w: w > 0)
    try:
        K, _, E = ct.lqr(A, B, Q, R)
    except Exception as exc:  # e.g. (A, B) not stabilisable for these weights
        raise ParameterError("Q", "these weights", "weights for which the Riccati equation "
                             "has a stabilising solution", str(exc)) from None
    K = np.asarray(K)
    return LinearStateFeedback(kp=K[:, :n], kd=K[:, n:]), np.asarray(E)
