"""The keys and shapes every 5-DOF run entry of a ``metrics.json`` has (shared by the CLI tests
and the full reproduction test)."""

REQUIRED = ["name", "controller", "observer", "aux", "initial_state", "T_c", "bound_s",
            "settling_time_s", "settling_time_overall_s", "settled_within_bound",
            "max_abs_tau_commanded", "max_abs_tau_applied", "tau_max", "saturation_fraction",
            "observer_error_max_after_Tc0", "final_abs_error", "rms_error_after_settling"]


def check_entry(m: dict) -> None:
    """Every required key is present, the per-DOF ones have five values, the verdict is a bool."""
    for key in REQUIRED:
        assert key in m, key
    for key in ("settling_time_s", "max_abs_tau_commanded", "max_abs_tau_applied", "tau_max",
                "saturation_fraction", "observer_error_max_after_Tc0", "final_abs_error",
                "rms_error_after_settling"):
        assert len(m[key]) == 5, key
    assert isinstance(m["settled_within_bound"], bool)
