"""Signal names of ptauv's python-control systems (:mod:`.python_control`, :mod:`.lqr`) and
the optional import of python-control itself."""

from __future__ import annotations

from typing import Any

from ..sim.scenario import Scenario


def require_control() -> Any:
    try:
        import control
    except ImportError as exc:  # pragma: no cover - the extra is installed in the tests
        raise ImportError("ptauv.interop.python_control needs python-control: "
                          "pip install 'ptauv[control]'") from exc
    return control


def measurement_names(scn: Scenario) -> list[str]:
    """The plant's outputs and the controller's measurement inputs: η names, then ν names."""
    return list(type(scn.vehicle).measurement_names())


def force_names(scn: Scenario, prefix: str = "tau") -> list[str]:
    """``tau_u, tau_v, …``: one body-frame force/moment per ν component."""
    return [f"{prefix}_{b}" for b in type(scn.vehicle).body_names]


def reference_names(scn: Scenario) -> list[str]:
    """``x_d, …, x_d_dot, …, x_d_ddot, …``: η_d, η̇_d, η̈_d in the vehicle's DOF order."""
    dofs = type(scn.vehicle).dof_names
    return ([f"{d}_d" for d in dofs] + [f"{d}_d_dot" for d in dofs]
            + [f"{d}_d_ddot" for d in dofs])


def state_names(scn: Scenario) -> list[str]:
    names = measurement_names(scn)
    th = scn.thrusters
    if th is not None and th.dynamics:
        names += [f"thrust_{j}" for j in range(th.n)]
    return names
