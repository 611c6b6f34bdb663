"""Linear state feedback on the tracking error plus the reference's feed-forward (a baseline;
the gain matrix usually comes from an LQR design on the error dynamics linearised along the
reference, :mod:`ptauv.interop.python_control`, ``docs/python_control.md``)."""

from __future__ import annotations

from typing import Any, ClassVar

import jax.numpy as jnp
import numpy as np
from jax import Array

from ...blocks import Param, ParameterError, param, pytree_block
from ...model.params import VehicleParams
from ...model.plant import reference_feedforward
from ...registry import register
from ..base import Controller, Logged
from ..signals import Signals

# The default gains: the LQR design of examples/lqr_design.py for the paper's Case 1 (the
# error dynamics linearised at t = 0 of eq 57's spiral, Bryson's rule with |e| ≤ 0.1 m or
# rad, |ė| ≤ 0.2 m/s or rad/s, |δτ| ≤ the paper's limits), rounded to 6 significant digits;
# tests/test_python_control.py recomputes it with control.lqr.
_KP = ((499.999, -0.00175856, 0.00876392, -0.999036, 0.671506),
       (0.000175709, 999.726, 2.26191e-08, 3.20457e-05, -13.6003),
       (0.0203583, -1.18538e-07, 999.78, 10.7342, 1.87991e-05),
       (0.903789, -4.93422e-07, -10.4786, 496.178, 0.000528116),
       (0.0713107, 11.7144, 2.92086e-06, -0.000798286, 502.316))
_KD = ((306.285, -0.0011035, -0.0029499, -0.00383479, 0.0130065),
       (-0.00167795, 620.292, -4.51545e-08, 9.12139e-08, -1.24551),
       (-0.00483545, -4.8677e-08, 607.765, 1.16046, 4.70361e-07),
       (-0.0239449, 3.74563e-07, 4.42051, 260.967, 1.03194e-05),
       (0.0812141, -5.11459, 1.79173e-06, 1.03194e-05, 261.104))
_GAIN_UNITS = "N or N·m per m, rad (row: τ component; column: error component)"


@register("controller", "linear")
@pytree_block
class LinearStateFeedback(Controller):
    """τ_c = τ_ff − K_p η_e − K_d η̇_e − F_r, i.e. τ_c = τ_ff − K [η_e; η̇_e] − F_r with
    K = [K_p  K_d] (n × 2n; η_e = η − η_d, η̇_e = J(η)ν − η̇_d in the η frame).

    τ_ff is the inverse dynamics of the controller's model along the reference
    (:func:`ptauv.model.plant.reference_feedforward`: the input that makes (η_d, η̇_d, η̈_d)
    an exact solution, evaluated at the reference's state, not the measured one), so the
    feedback acts on the error dynamics linearised along the reference — what an LQR design
    on ``tracking_error_rate``'s Jacobians assumes. F_r is the observer's estimate of the
    lumped disturbance (0 with ``observer = "none"``). Gains in force units per error unit
    (row i: τ component i; column j: η component j of η_e or η̇_e). No settling bound.
    """

    kp: Any = param(_KP, units=_GAIN_UNITS, doc="K_p: the n × n gain on η_e (rows: τ)",
                    dof=True)
    kd: Any = param(_KD, units=_GAIN_UNITS.replace("per m, rad", "per m/s, rad/s"),
                    doc="K_d: the n × n gain on η̇_e (rows: τ)", dof=True)

    file_inputs: ClassVar[dict[str, Param]] = {
        "K": Param(None, optional=True, matrix=True, name="K", units=_GAIN_UNITS,
                   doc="K = [K_p K_d], the n × 2n gain on [η_e; η̇_e] (e.g. control.lqr's); "
                   "instead of kp and kd"),
    }

    logged: ClassVar[dict[str, Logged]] = {
        "tau_ff": Logged("reference feed-forward τ_ff", "N, N, N, N·m, N·m", "body"),
    }

    @classmethod
    def apply_inputs(cls, table: dict[str, Any]) -> dict[str, Any]:
        """A file's ``K`` (n × 2n) split into ``kp`` and ``kd``."""
        table = dict(table)
        K = table.pop("K", None)
        if K is None:
            return table
        for name, default in (("kp", _KP), ("kd", _KD)):  # a validated table holds defaults
            if name in table and not np.array_equal(np.asarray(table[name], dtype=float),
                                                    np.asarray(default)):
                raise ParameterError("K", f"given with {name}", "K alone, or kp and kd")
        allowed = "an n × 2n matrix: one row per τ component, the columns [η_e, η̇_e]"
        try:
            K = np.asarray(K, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError("K", "rows of different lengths", allowed) from None
        if K.ndim != 2 or K.shape[1] != 2 * K.shape[0]:
            raise ParameterError("K", f"a matrix of shape {K.shape}", allowed)
        n = K.shape[0]
        table["kp"], table["kd"] = K[:, :n].tolist(), K[:, n:].tolist()
        return table

    def _validate(self) -> None:
        for name in ("kp", "kd"):
            shape = np.shape(getattr(self, name))
            if len(shape) < 2 or shape[-1] != shape[-2]:
                raise ParameterError(f"{name}", f"an array of shape {shape}",
                                     "a square n × n matrix (one row per τ component, one "
                                     "column per DOF)")

    def init_state(self, sig: Signals, vehicle: VehicleParams) -> tuple[()]:
        return ()

    def command(self, state: Any, sig: Signals, vehicle: VehicleParams,
                F_r: Array) -> tuple[Array, dict[str, Array]]:
        ff = reference_feedforward(vehicle, (sig.eta_d, sig.deta_d, sig.ddeta_d))
        fb = jnp.asarray(self.kp) @ sig.eta_e + jnp.asarray(self.kd) @ sig.deta_e
        return ff - fb - F_r, {"tau_ff": ff}

    def state_derivative(self, state: Any, *args: Any) -> tuple[()]:
        return ()

    def scaled(self, c: float) -> LinearStateFeedback:
        """Bandwidth scaled by ``c`` (docs/compare.md): K_p·c², K_d·c."""
        return LinearStateFeedback(kp=np.asarray(self.kp) * c**2, kd=np.asarray(self.kd) * c)
