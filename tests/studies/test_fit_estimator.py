"""The fit's estimator (studies/fit.py) without a model: the weighted residual, the central
differences, the identifiability check, the continuation's horizons and the budget of model
runs, each against what it must compute in closed form."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from studies import fit as F


class Linear:
    """A stand-in for the evaluator: outputs A x (exactly linear), counting its runs."""

    def __init__(self, A, budget=math.inf):
        self.A, self.count, self.budget = np.asarray(A, float), 0, budget

    def __call__(self, xs):
        if self.count + len(xs) > self.budget:
            raise F.BudgetSpent(self.count)
        self.count += len(xs)
        return [(self.A @ x).reshape(-1, 1) for x in xs]


def test_the_residual_is_the_model_minus_the_record_over_sigma_and_a_failed_run_is_far_off():
    y, record, sigma = np.array([[1.0, 4.0], [3.0, 8.0]]), np.array([[0.0, 2.0], [1.0, 2.0]]), np.array([0.5, 2.0])
    np.testing.assert_array_equal(F.weighted(y, record, sigma), [2.0, 1.0, 4.0, 3.0])
    assert np.all(F.weighted(None, record, sigma) == F.FAILED_RESIDUAL) and F.FAILED_RESIDUAL > 1e3


@given(st.lists(st.floats(0.5, 5.0), min_size=2, max_size=4))
def test_central_differences_are_exact_for_a_linear_model_and_take_two_runs_a_parameter(x):
    x = np.array(x)
    p = len(x)
    A = np.arange(1.0, 3 * p + 1).reshape(3, p)
    model = Linear(A)
    J = F.jacobian(model, x, np.zeros((3, 1)), np.array([2.0]), np.zeros(p), np.full(p, 10.0))
    np.testing.assert_allclose(J, A / 2.0, rtol=1e-9)
    assert model.count == 2 * p


def test_a_parameter_at_its_bound_takes_the_difference_inside():
    model = Linear([[3.0, 1.0]])
    x = np.array([1.0, 2.0])
    J = F.jacobian(model, x, np.zeros((1, 1)), np.ones(1), np.array([1.0, 0.0]), np.array([5.0, 2.0]))
    np.testing.assert_allclose(J, [[3.0, 1.0]], rtol=1e-9)


def test_identifiability_names_the_combination_a_record_cannot_see():
    """Two parameters that only their sum reaches: rank 1, a condition past any limit, the combination
    c_t - c_n of relative changes at x = (1, 1) (the singular vector, its largest coefficient 1)."""
    J = np.array([[1.0, 1.0], [2.0, 2.0]])
    out = F.identifiability(J, np.array([1.0, 1.0]), ["c_t", "c_n"])
    assert out["rank"] == 1 and not out["ok"] and out["condition"] > F.IDENTIFIABILITY_LIMIT
    assert out["combination"] in ("c_t - c_n (relative changes)", "- c_t + c_n (relative changes)")
    good = F.identifiability(np.eye(2), np.array([1.0, 4.0]), ["a", "b"])
    assert good["ok"] and good["rank"] == 2 and good["condition"] == pytest.approx(4.0)


def test_a_condition_past_the_limit_is_not_identifiable():
    J = np.diag([1.0, 1.0 / (10 * F.IDENTIFIABILITY_LIMIT)])
    assert not F.identifiability(J, np.ones(2), ["a", "b"])["ok"]
    J = np.diag([1.0, 1.0 / (0.1 * F.IDENTIFIABILITY_LIMIT)])
    assert F.identifiability(J, np.ones(2), ["a", "b"])["ok"]


@given(st.floats(0.0, 5.0), st.floats(0.6, 100.0))
def test_the_horizons_double_from_the_first_and_end_at_the_records_end(t0, span):
    h = F.horizons(np.array([t0, t0 + span]))
    assert h[-1] == t0 + span and h == sorted(h) and len(set(h)) == len(h)
    assert h[0] == pytest.approx(t0 + F.FIRST_HORIZON)
    for a, b in zip(h[:-2], h[1:-1]):
        assert b - t0 == pytest.approx(2 * (a - t0))


def test_the_evaluator_counts_every_run_and_refuses_past_its_budget(monkeypatch):
    problem = F.Problem("unused.ssp", "s", (), np.zeros(1), ("a",), 1.0)
    evaluate = F.Evaluator(problem, budget=3)
    seen = []
    monkeypatch.setattr(F, "model_outputs", lambda problem, x: seen.append(x) or np.zeros((1, 1)))
    evaluate([np.zeros(1), np.ones(1)])
    assert evaluate.count == 2
    other = evaluate.on(problem)
    with pytest.raises(F.BudgetSpent):
        other([np.zeros(1), np.ones(1)])
    assert other.count == evaluate.count == 2 and len(seen) == 2
    evaluate.count_run()
    assert evaluate.count == 3
    with pytest.raises(F.BudgetSpent):
        evaluate.count_run()


def test_the_interval_is_the_estimate_plus_minus_1_96_standard_errors():
    r = F.FitResult(["a"], np.array([2.0]), np.array([0.5]), np.eye(1), {}, {}, {}, True, "", 1, None, None, None)
    np.testing.assert_allclose(r.interval(), [[2.0 - 0.98, 2.0 + 0.98]])


# ------------------------------------------------------------- what mutation testing asked for
def test_the_steps_of_the_differences_are_relative_to_each_parameter():
    """Each parameter is moved by FD_STEP times its size (1e-8 at least), up and down."""
    seen = []

    def record(xs):
        seen.extend(xs)
        return [np.zeros((1, 1)) for _ in xs]
    x = np.array([0.25, 40.0])
    F.jacobian(record, x, np.zeros((1, 1)), np.ones(1), np.zeros(2), np.full(2, 100.0))
    moved = np.array([s - x for s in seen])
    np.testing.assert_allclose(moved, [[F.FD_STEP * 0.25, 0], [0, F.FD_STEP * 40.0],
                                       [-F.FD_STEP * 0.25, 0], [0, -F.FD_STEP * 40.0]], rtol=1e-12, atol=0)


def test_identifiability_is_of_relative_changes_with_rank_condition_and_singular_values():
    J = np.array([[1.0, 1.0, 0.0], [0.0, 1.0, 2.0], [1.0, 0.0, 1.0]])
    x = np.array([1.0, 3.0, 0.5])
    out = F.identifiability(J, x, ["a", "b", "c"])
    s = np.linalg.svd(J * x, compute_uv=False)            # S = J diag(x): relative changes
    assert out["parameters"] == 3 and out["rank"] == 3
    np.testing.assert_allclose(out["singular_values"], s, rtol=1e-12)
    assert out["condition"] == pytest.approx(s[0] / s[2], rel=1e-12) and out["ok"]


@pytest.mark.parametrize("J,x,combination", [
    ([[1.0, 2.0], [2.0, 4.0]], [1.0, 1.0], "Xa - 0.5 b (relative changes)"),         # null vector (2, -1) / 2
    ([[2.0, -1.0], [4.0, -2.0]], [1.0, 1.0], "0.5 a + b (relative changes)"),        # (1, 2) / 2
    ([[1.0, 2.0, 0.0], [0.0, 0.0, 1.0], [2.0, 4.0, 0.0]], [1.0, 1.0, 1.0], "a - 0.5 b (relative changes)"),
])
def test_the_combination_is_the_null_direction_its_largest_coefficient_one(J, x, combination):
    names = ["Xa" if combination.startswith("Xa") else "a", "b", "c"][:len(x)]       # a name may start with X
    out = F.identifiability(np.array(J), np.array(x), names)
    assert not out["ok"] and out["rank"] == len(x) - 1
    assert out["combination"] in (combination, _negated(combination))


def _negated(text):
    """The same combination with every sign turned (the singular vector's sign is arbitrary)."""
    words = text.replace(" (relative changes)", "").split(" ")
    flipped = ["-" if w == "+" else "+" if w == "-" else w for w in words]
    out = " ".join(flipped if words[0] in "+-" else ["-", *flipped])
    return out.lstrip("+ ") + " (relative changes)"


def test_the_rank_tolerance_is_relative_to_the_largest_singular_value_and_the_count():
    """tol = s_max p 1e-10: a singular value below it does not count, one above does; a
    singular direction gives an infinite condition without a division by zero."""
    import warnings
    assert F.identifiability(np.diag([1.0, 1.5e-10]), np.ones(2), ["a", "b"])["rank"] == 1
    assert F.identifiability(np.diag([1.0, 3e-10]), np.ones(2), ["a", "b"])["rank"] == 2
    assert F.identifiability(np.diag([0.5, 1e-11]), np.ones(2), ["a", "b"])["rank"] == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = F.identifiability(np.diag([1.0, 1.0, 0.0]), np.ones(3), ["a", "b", "c"])
    assert out["condition"] == math.inf and out["rank"] == 2
    assert F.identifiability(np.zeros((2, 2)), np.ones(2), ["a", "b"])["rank"] == 0


def test_the_horizons_of_a_record_of_many_samples():
    assert F.horizons(np.linspace(1.0, 9.0, 801)) == [1.5, 2.0, 3.0, 5.0, 9.0]


def test_an_evaluator_runs_its_problem_at_each_point_in_order_and_counts_across_stages(monkeypatch):
    problem, other = (F.Problem("a.ssp", "s", (), np.zeros(1), ("a",), 1.0),
                      F.Problem("b.ssp", "s", (), np.zeros(1), ("a",), 1.0))
    runs = []
    monkeypatch.setattr(F, "model_outputs", lambda p, x: runs.append((p.ssp, float(x[0]))) or x.reshape(1, 1))
    evaluate = F.Evaluator(problem, budget=5)
    out = evaluate([np.array([1.0]), np.array([2.0])])
    assert [float(y[0, 0]) for y in out] == [1.0, 2.0]
    evaluate.on(other)([np.array([3.0]), np.array([4.0]), np.array([5.0])])     # exactly the budget
    assert runs == [("a.ssp", 1.0), ("a.ssp", 2.0), ("b.ssp", 3.0), ("b.ssp", 4.0), ("b.ssp", 5.0)]
    assert evaluate.count == 5
    with pytest.raises(F.BudgetSpent) as spent:
        evaluate([np.array([6.0])])
    assert spent.value.args == (5,)
    with pytest.raises(F.BudgetSpent) as spent:
        evaluate.count_run()
    assert spent.value.args == (5,)


def test_an_evaluator_with_a_pool_runs_there_and_its_stages_share_it(monkeypatch):
    import threading
    from concurrent.futures import ThreadPoolExecutor
    problem = F.Problem("a.ssp", "s", (), np.zeros(1), ("a",), 1.0)
    where = []
    monkeypatch.setattr(F, "model_outputs",
                        lambda p, x: where.append((p is problem, threading.current_thread().name)) or x)
    with ThreadPoolExecutor(2, thread_name_prefix="fitpool") as pool:
        evaluate = F.Evaluator(problem, pool=pool)
        assert [float(y[0]) for y in evaluate([np.array([1.0]), np.array([2.0])])] == [1.0, 2.0]
        evaluate.on(problem)([np.array([3.0])])
    assert len(where) == 3 and all(mine and name.startswith("fitpool") for mine, name in where)


def test_an_evaluator_of_several_workers_starts_its_own_pool_and_closes_it():
    problem = F.Problem("a.ssp", "s", (), np.zeros(1), ("a",), 1.0)
    one = F.Evaluator(problem, workers=1)
    assert one._pool is None and one._local is None
    one.close()                                     # nothing to stop
    two = F.Evaluator(problem, workers=2)
    try:
        assert two._local is not None and two._pool is two._local.executor
        assert two.problem is problem and two.on(problem)._pool is two._pool
    finally:
        two.close()
    with pytest.raises(RuntimeError):               # its workers are stopped
        two._pool.submit(print)


def test_a_pool_that_breaks_is_one_error_naming_the_way_out():
    from concurrent.futures.process import BrokenProcessPool

    from cosim.instance import SimulationError

    class Broken:
        def map(self, fn, args):
            raise BrokenProcessPool("gone")
    evaluate = F.Evaluator(F.Problem("a.ssp", "s", (), np.zeros(1), ("a",), 1.0), pool=Broken())
    with pytest.raises(SimulationError) as died:
        evaluate([np.ones(1), np.ones(1)])
    assert str(died.value).startswith("a fit worker process died (an FMU crashed it, or the system killed it, e.g. "
                                      "out of memory) while it ran the model at one of 2 parameter vectors: run the "
                                      "fit with --workers 1 to see which")
