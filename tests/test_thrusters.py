"""Thruster layouts, attainability and the in-loop allocator against a reference QP solver."""

import numpy as np
import pytest

import ptauv  # noqa: F401  (x64)
from ptauv.layout_file import layout_from_dict, load_layout
from ptauv.model.attainability import attainability, failure_table, intercepts
from ptauv.model.thrusters import Thruster, ThrusterError, ThrusterLayout

TAU_MAX = np.array([50.0, 100.0, 100.0, 50.0, 50.0])


def test_columns_are_direction_and_moment():
    t = Thruster("lat", (0.6, 0.0, 0.0), (0.0, 1.0, 0.0), -10, 10)
    np.testing.assert_allclose(t.column6(), [0, 1, 0, 0, 0, 0.6])  # yaw = x·f
    v = Thruster("vert", (-0.5, 0.0, 0.0), (0.0, 0.0, 1.0), -10, 10)
    np.testing.assert_allclose(v.column6(), [0, 0, 1, 0, 0.5, 0])  # pitch = −x·f
    lay = ThrusterLayout.from_thrusters([t, v])
    np.testing.assert_allclose(lay.B, [[0, 0], [1, 0], [0, 1], [0, 0.5], [0.6, 0]])


def test_roll_moment_is_refused_naming_the_thruster():
    off = Thruster("lat_high", (0.0, 0.0, -0.1), (0.0, 1.0, 0.0), -10, 10)  # roll −z·f ≠ 0
    with pytest.raises(ThrusterError, match="lat_high.*roll|roll.*lat_high"):
        ThrusterLayout.from_thrusters([off])
    with pytest.raises(ThrusterError, match="unit vector"):
        ThrusterLayout.from_thrusters([Thruster("a", (0, 0, 0), (1.0, 1.0, 0.0), -1, 1)])
    with pytest.raises(ThrusterError, match="f_min"):
        ThrusterLayout.from_thrusters([Thruster("a", (0, 0, 0), (1.0, 0, 0), 5, 1)])


def test_attainability_of_a_diagonal_layout_is_the_smallest_ratio():
    """One thruster per DOF: the box is attainable up to min_i min(f_max,i, −f_min,i)/τ_max,i,
    and the intercepts are the per-sign ratios."""
    lo = -np.array([40.0, 120.0, 90.0, 60.0, 25.0])
    hi = np.array([60.0, 100.0, 150.0, 50.0, 75.0])
    lay = ThrusterLayout.from_matrix(np.eye(5), lo, hi)
    assert attainability(lay, TAU_MAX) == pytest.approx(np.min(np.minimum(-lo, hi) / TAU_MAX))
    np.testing.assert_allclose(intercepts(lay, TAU_MAX), np.stack([-lo, hi], 1) / TAU_MAX[:, None],
                               rtol=1e-9)
    dead = lay.failed([2])
    assert dead.rank() == 4 and attainability(dead, TAU_MAX) == 0.0  # heave under-actuated


def test_shipped_layout_is_redundant():
    """λ* ≥ 1 healthy; rank 5 and λ* > 0 after every single failure (docs/thrusters.md)."""
    lay = load_layout("auv8")
    assert lay.n == 8 and np.allclose(lay.B[:, :2].sum(axis=1), [2, 0, 0, 0, 0])
    rows = failure_table(lay, TAU_MAX, 1)
    assert rows[0]["failed"] == () and rows[0]["lambda_star"] >= 1.0
    for r in rows[1:]:
        assert r["rank"] == 5 and r["lambda_star"] > 0.3, r
    both_stern = lay.failed([0, 1])
    assert both_stern.rank() == 4 and attainability(both_stern, TAU_MAX) == 0.0


def test_layout_file_errors_name_the_field():
    with pytest.raises(ThrusterError, match="thruster.0.f_max"):
        layout_from_dict({"thruster": [{"name": "a", "position": [0, 0, 0],
                                        "direction": [1, 0, 0], "f_min": -1}]})
    with pytest.raises(ThrusterError, match="either"):
        layout_from_dict({"name": "x"})
    with pytest.raises(ThrusterError, match="5×n"):
        layout_from_dict({"matrix": [[1, 0], [0, 1]], "f_min": [-1, -1], "f_max": [1, 1]})
    lay = layout_from_dict({"matrix": np.eye(5).tolist(), "f_min": [-1] * 5, "f_max": [1] * 5})
    assert lay.names == ("T1", "T2", "T3", "T4", "T5")


def test_thrusters_command(tmp_path):
    from typer.testing import CliRunner

    from ptauv.cli import app

    r = CliRunner().invoke(app, ["thrusters", "auv8", "--failures", "1"])
    assert r.exit_code == 0, r.output
    assert "none (healthy)" in r.output and "vert_stern" in r.output and "1.064" in r.output
    bad = tmp_path / "bad.toml"
    bad.write_text('[[thruster]]\nname = "a"\nposition = [0, 0, -0.2]\ndirection = [0, 1, 0]\n'
                   "f_min = -1.0\nf_max = 1.0\n")
    r = CliRunner().invoke(app, ["thrusters", str(bad)])
    assert r.exit_code == 2 and "roll" in r.output


# ---------------------------------------------------------------------------------------------
# the allocator
# ---------------------------------------------------------------------------------------------
def _random_cases(n_cases, rng):
    cases = []
    for _ in range(n_cases):
        n = int(rng.choice([6, 8, 10]))
        B = rng.normal(size=(5, n))
        hi = rng.uniform(20, 80, n)
        lo = -rng.uniform(0.3, 1.0, n) * hi
        dead = rng.uniform(size=n) < 0.15
        lo[dead] = hi[dead] = 0.0
        stuck = (rng.uniform(size=n) < 0.1) & ~dead
        v = rng.uniform(lo, hi)
        lo[stuck] = hi[stuck] = v[stuck]
        tau = rng.normal(size=5) * 60 * rng.choice([0.2, 1.0, 3.0])  # feasible and not
        cases.append((B, tau, lo, hi, rng.uniform(0.5, 2.0, 5), rng.uniform(0.5, 2.0, n)))
    return cases


class _Reference:
    """Both stages with cvxpy (Clarabel, tight tolerances), built once per layout size as
    parametrised problems (DPP: each case only sets the parameters, no re-canonicalisation):
    stage 1 min ‖diag(q)(B x − τ)‖² as ‖(diag(q)B) x − q∘τ‖², stage 2 min ‖w∘f‖² with B f = y*.
    ``solve`` returns y*, f* and whether the solver reported an accurate optimum."""

    def __init__(self, n: int) -> None:
        import cvxpy as cp

        self.cp = cp
        self.QB, self.qtau = cp.Parameter((5, n)), cp.Parameter(5)
        self.B, self.y = cp.Parameter((5, n)), cp.Parameter(5)
        self.lo, self.hi, self.w = cp.Parameter(n), cp.Parameter(n), cp.Parameter(n, nonneg=True)
        self.x, self.f = cp.Variable(n), cp.Variable(n)
        self.p1 = cp.Problem(cp.Minimize(cp.sum_squares(self.QB @ self.x - self.qtau)),
                             [self.x >= self.lo, self.x <= self.hi])
        self.p2 = cp.Problem(cp.Minimize(cp.sum_squares(cp.multiply(self.w, self.f))),
                             [self.B @ self.f == self.y, self.f >= self.lo, self.f <= self.hi])
        assert self.p1.is_dpp() and self.p2.is_dpp()

    def solve(self, B, tau, lo, hi, q, w):
        """The parametrised solve where Clarabel reports both stages optimal; otherwise the
        problems built afresh in their direct form (:func:`_reference_direct`), as judged."""
        self.QB.value, self.qtau.value = q[:, None] * B, q * tau
        self.lo.value, self.hi.value, self.B.value, self.w.value = lo, hi, B, w
        try:
            self.p1.solve(solver="CLARABEL", **_TOL)
            if self.p1.status == "optimal":
                y = B @ self.x.value
                self.y.value = y
                self.p2.solve(solver="CLARABEL", **_TOL)
                if self.p2.status == "optimal":
                    return y, self.f.value, True
        except self.cp.error.SolverError:
            pass
        return _reference_direct(B, tau, lo, hi, q, w)


_TOL = dict(tol_gap_abs=1e-13, tol_gap_rel=1e-13, tol_feas=1e-13)


def _reference_direct(B, tau, lo, hi, q, w):
    """Both stages built for this case (the form the tolerances of the test were set on)."""
    import cvxpy as cp

    x = cp.Variable(B.shape[1])
    p1 = cp.Problem(cp.Minimize(cp.sum_squares(cp.multiply(q, B @ x - tau))),
                    [x >= lo, x <= hi])
    p1.solve(solver="CLARABEL", **_TOL)
    y = B @ x.value
    f = cp.Variable(B.shape[1])
    p2 = cp.Problem(cp.Minimize(cp.sum_squares(cp.multiply(w, f))),
                    [B @ f == y, f >= lo, f <= hi])
    p2.solve(solver="CLARABEL", **_TOL)
    return y, f.value, p1.status == "optimal" and p2.status == "optimal"


@pytest.mark.slow
@pytest.mark.parametrize("n_thr", [6, 8, 10])
def test_allocation_matches_a_reference_qp_solver(n_thr):
    """Thousands of random τ_c on random, faulted (dead and stuck thrusters) layouts, feasible
    and infeasible: f* and B f* equal the reference to 1e-6 wherever the reference reports an
    accurate optimum (and, as measured, also where Clarabel flags its answer "inaccurate" on
    rank-deficient faulted layouts: those agree to 1e-8); where they would differ, ours must be
    at least as good in both stages."""
    import warnings

    import jax
    import jax.numpy as jnp

    from ptauv.model.allocation import allocate

    rng = np.random.default_rng(100 + n_thr)
    cases = [c for c in _random_cases(3000, rng) if c[0].shape[1] == n_thr][:700]
    alloc = jax.jit(jax.vmap(lambda *a: allocate(*a)))  # the default cap, 3n
    res = alloc(*[jnp.asarray(np.stack([c[k] for c in cases])) for k in range(6)])
    f, y = np.asarray(res.f), np.asarray(res.y)
    assert np.asarray(res.converged).all()
    inaccurate = 0
    ref = _Reference(n_thr)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for i, (B, tau, lo, hi, q, w) in enumerate(cases):
            assert np.all(f[i] >= lo - 1e-12) and np.all(f[i] <= hi + 1e-12)
            yr, fr, ok = ref.solve(B, tau, lo, hi, q, w)
            scale = max(1.0, np.max(np.abs(fr)))
            if np.max(np.abs(f[i] - fr)) <= 1e-6 * scale:
                np.testing.assert_allclose(y[i], yr, atol=1e-6 * max(1.0, np.max(np.abs(yr))))
                continue
            assert not ok, i  # a disagreement only where the reference reports inaccuracy,
            inaccurate += 1  # and then ours must be no worse than the reference
            o1 = lambda v, q=q, tau=tau: np.sum((q * (v - tau)) ** 2)  # noqa: E731
            assert o1(y[i]) <= o1(yr) + 1e-9 * (1 + o1(yr)), i
            if np.max(np.abs(y[i] - yr)) <= 1e-6 * max(1.0, np.max(np.abs(yr))):
                assert np.sum((w * f[i]) ** 2) <= np.sum((w * fr) ** 2) * (1 + 1e-9) + 1e-12
    assert inaccurate <= 0.01 * len(cases), inaccurate


def test_attainable_command_is_met_exactly_with_least_weighted_thrust():
    """Inside the attainable set B f* = τ_c; with equal weights and no bound active, f* is the
    minimum-norm (pseudo-inverse) solution."""
    import jax.numpy as jnp

    from ptauv.model.allocation import allocate

    lay = load_layout("auv8")
    tau = np.array([10.0, -20.0, 15.0, 5.0, -8.0])
    r = allocate(jnp.asarray(lay.B), jnp.asarray(tau), jnp.asarray(lay.f_min),
                 jnp.asarray(lay.f_max), jnp.ones(5), jnp.ones(8))
    np.testing.assert_allclose(np.asarray(r.y), tau, atol=1e-10)
    np.testing.assert_allclose(np.asarray(r.f), np.linalg.pinv(lay.B) @ tau, atol=1e-10)
    big = allocate(jnp.asarray(lay.B), jnp.asarray(10 * tau), jnp.asarray(lay.f_min),
                   jnp.asarray(lay.f_max), jnp.ones(5), jnp.ones(8))
    f = np.asarray(big.f)
    assert np.any(np.isclose(f, lay.f_max) | np.isclose(f, lay.f_min))  # saturated
    pinv = np.clip(np.linalg.pinv(lay.B) @ (10 * tau), lay.f_min, lay.f_max)
    err = lambda ff: np.sum((lay.B @ ff - 10 * tau) ** 2)  # noqa: E731
    assert err(f) < err(pinv)  # better than a clipped pseudo-inverse


@pytest.mark.slow
def test_fixed_cost_and_early_stop_agree():
    """The scan (fixed cost) and the while loop (stops at convergence) give the same thrusts,
    vmapped, and one call under jit equals the vmapped lane."""
    import jax
    import jax.numpy as jnp

    from ptauv.model.allocation import allocate

    rng = np.random.default_rng(7)
    cases = [c for c in _random_cases(600, rng) if c[0].shape[1] == 8][:150]
    args = [jnp.asarray(np.stack([c[k] for c in cases])) for k in range(6)]
    a = jax.jit(jax.vmap(lambda *x: allocate(*x)))(*args)
    b = jax.jit(jax.vmap(lambda *x: allocate(*x, fixed=True)))(*args)
    np.testing.assert_allclose(np.asarray(a.f), np.asarray(b.f), rtol=0, atol=1e-12)
    one = jax.jit(allocate)(*[x[5] for x in args])
    np.testing.assert_allclose(np.asarray(one.f), np.asarray(a.f[5]), rtol=0, atol=1e-12)
