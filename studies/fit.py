"""Fit a model to a recorded run (``snake-cosim fit``, :func:`fit`): weighted least squares on
the archive's FMUs, with the identifiability of the parameters checked first.

The model is the archive's set with the fitted parameters changed (a bare per-link name ties
every link, as ``-v`` does: ``plant.c_t``; ``plant.m[3]`` is one link). Its residual is

    r = (y_model(t_k) - y_k) / sigma_j      for every record sample k and recorded column j,

y_model interpolated linearly at the record's times (the model is sampled at its step, the
record wherever it was: the model's output is interpolated, never the record). sigma_j is the
column's noise: given (``sigmas``), else estimated from the residuals (the root mean square of
the column's residuals), and the estimate re-solved with those weights until they settle
(iteratively re-weighted least squares, :func:`_reweighted`): so columns of different units
weigh by their own noise, and the covariance below is that of the estimator used.
scipy.optimize.least_squares (trust region reflective, within the
bounds) minimises sum r^2; its Jacobian by finite differences, the perturbed runs in parallel.

At the solution, with J the Jacobian of the weighted residuals: covariance C = (J^T J)^-1
(sigma_j known or estimated: the residuals are unit-variance), standard errors sqrt(diag C),
correlations C_ij / (se_i se_j), 95 % intervals estimate +- 1.96 se.

Identifiability (before any iteration): S = J(x0) diag(x0), the sensitivity to relative changes.
Its singular values s_1 >= ... >= s_p: rank (s_i > s_1 p eps_fd) and the scaled condition number
s_1 / s_p. Past IDENTIFIABILITY_LIMIT (1e8) or rank-deficient, the right singular vector of s_p
names the combination of parameters the record cannot determine (e.g. c_t + c_n on isotropic
ground seen only through the centre of mass), and the fit is refused (``force`` fits anyway).

The residual model behind the intervals: independent Gaussian noise per column, sigma_j
estimated per column (or given), N samples per column, p parameters. At the solution the
residuals are checked against it (studies.fit_diagnostics: their lag-1 autocorrelation, chi^2
against a given sigma, a record with no noise) and what fails is noted and warned.
"""
from __future__ import annotations

import json
import math
import os
import time
import warnings
from concurrent.futures import Executor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.instance import SimulationError
from cosim.records import read_csv_table, read_text_file
from cosim.system import as_system
from fmu_framework.numbers import read_number

from .fit_diagnostics import diagnostics
from .fit_diagnostics import notes as residual_notes
from .options import AppendOnce, positive_int
from .sweep.pool import LocalPool

#: the scaled condition number past which a combination is called undeterminable
IDENTIFIABILITY_LIMIT = 1e8
#: relative step of the finite differences (central): 1e-4, far above the runs' round-off (1e-16
#: of a signal), so a direction the record does not see gives a singular value near 0, not noise
FD_STEP = 1e-4
#: the least weight scale of a column [its unit]: a column that hardly moves (the centre of mass
#: on isotropic ground, 1e-16 m of round-off) is not weighed by its round-off
QUIET = 1e-6
#: the residual of a model that failed at a trial point: large and finite (the optimiser backs off)
FAILED_RESIDUAL = 1e6


class FitError(ValueError):
    """A record, parameter or bound the fit cannot use (the text names it)."""


@dataclass(frozen=True)
class Parameter:
    """A fitted parameter: its name as given, the FMU variables it sets, bounds and start."""
    name: str
    variables: tuple[str, ...]
    lower: float
    upper: float
    start: float


@dataclass
class Record:
    """The recorded run: sample times, columns (``component.variable``), and what was assumed."""
    path: Path
    time: np.ndarray
    columns: dict[str, np.ndarray]
    notes: list[str] = field(default_factory=list)


def read_record(path, system, stop_time: float, only: list[str] | None = None,
                parameter_set: str | None = None) -> Record:
    """The record's CSV (time first, any subset of the archive's outputs, any sample times),
    read by the one reader of user CSV files (cosim.records: each cell a finite number, the
    file's line and the column named where one is not) and checked: a time column, increasing
    times within [start, ``stop_time``], only the archive's outputs, units (from a
    ``.meta.json`` beside it) the archive's; ``only``: the columns fitted (default: every one)."""
    path = Path(path)
    table, data = _record_table(path)
    names = table.header
    t = _record_time(table, data, system.experiment.start_time, stop_time)
    outputs = _outputs(system)
    twice = next((c for c in only or () if list(only or ()).count(c) > 1), None)
    if twice is not None:
        raise FitError(f"--column {twice} is given twice: give it once")
    missing = [c for c in only or () if c not in names]
    if missing:
        raise FitError(f"{path}: has no column {missing[0]!r}")
    columns = {}
    for j, name in enumerate(names[1:], start=1):
        if only and name not in only:
            continue
        if name not in outputs:
            raise FitError(f"{path}: column {name!r} is not an output of the archive's FMUs")
        columns[name] = data[:, j]
    if not columns:
        raise FitError(f"{path}: no column besides time")
    return Record(path, t, columns, _check_units(path, columns, system, parameter_set))


def _record_table(path: Path):
    """The record's table and its cells as numbers; FitError saying what is wrong, and where."""
    try:
        table = read_csv_table(path, "time and the archive's outputs", "record")
        return table, table.numbers(finite=True)
    except FileNotFoundError as exc:
        raise FitError(str(exc)) from None
    except OSError as exc:
        raise FitError(f"{path}: cannot be read: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise FitError(str(exc)) from None


def _record_time(table, data, start: float, stop: float) -> np.ndarray:
    """The time column: first, two or more samples, increasing, within [start, stop]."""
    if table.header[0] != "time":
        raise FitError(f"{table.path}: the first column must be 'time' (it is {table.header[0]!r})")
    t = data[:, 0]
    if len(t) < 2:
        raise FitError(f"{table.path}: one row of samples (line {table.rows[0][0]}): a record needs two or more")
    falls = np.flatnonzero(np.diff(t) <= 0)
    if len(falls):
        k = int(falls[0]) + 1
        raise FitError(f"{table.where(table.rows[k][0], 0)}: time must increase from row to row "
                       f"({t[k - 1]!r} on line {table.rows[k - 1][0]}, then {t[k]!r})")
    if t[0] < start or t[-1] > stop + 1e-9:
        raise FitError(f"{table.path}: time spans {t[0]:g}..{t[-1]:g} s, beyond the run's "
                       f"{start:g}..{stop:g} s")
    return t


def _outputs(system) -> set[str]:
    return {f"{c}.{n}" for c, vs in system.variables.items() for n, v in vs.items() if v.causality == "output"}


def _check_units(path: Path, columns: dict, system, parameter_set: str | None = None) -> list[str]:
    """What the record's ``.meta.json`` says, read or refused, never ignored: its units must be
    the archive's, time included (the archive's unit definitions convert none of them, so
    another unit is refused, naming it); a record of another archive or set is fitted with a
    warning. The notes for fit.md."""
    meta_path = path.with_suffix(".meta.json")
    if not os.path.lexists(meta_path):
        return [f"{path.name} has no .meta.json: the archive's units assumed"]
    try:
        text = read_text_file(meta_path, "the record's metadata")
    except (OSError, ValueError) as exc:
        raise FitError(str(exc)) from None
    try:
        meta = json.loads(text)
    except ValueError as exc:
        raise FitError(f"{meta_path}: is not valid JSON ({exc}): correct it, or remove it to assume "
                       "the archive's units") from None
    if not isinstance(meta, dict) or not isinstance(meta.get("units", {}), dict):
        raise FitError(f"{meta_path}: expected a JSON object whose 'units' maps columns to units")
    units, ours = meta.get("units", {}), {"time": "s", **system.units()}
    for name in ("time", *columns):
        if name in units and units[name] != ours.get(name, units[name]):
            raise FitError(f"{path}: column {name!r} is in {units[name]!r}, the archive's in {ours[name]!r}, "
                           "and its unit definitions convert none: give the record in the archive's units")
    notes = []
    if isinstance(meta.get("ssp"), str) and Path(meta["ssp"]).name != Path(system.path).name:
        notes.append(f"{meta_path.name} names the archive {Path(meta['ssp']).name}, not {Path(system.path).name}")
    if isinstance(meta.get("parameter_set"), str) and parameter_set and meta["parameter_set"] != parameter_set:
        notes.append(f"{meta_path.name} names the set {meta['parameter_set']!r}, the fit starts from {parameter_set!r}")
    for note in notes:
        warnings.warn(f"the record {path.name}: {note}", UserWarning, stacklevel=3)
    return notes


def parse_parameters(system, parameter_set: str, specs: list[str]) -> list[Parameter]:
    """``NAME=LOW:HIGH`` or ``NAME=LOW:HIGH:START`` (START default: the set's value), each a
    parameter of the archive's FMUs (not an input or output), not inert under the set, with
    lower < upper and the start within."""
    from .parameters import check_variant
    out = []
    for spec in specs:
        name, _, bounds = spec.partition("=")
        parts = bounds.split(":")
        try:
            numbers = [read_number(x) for x in parts]
        except ValueError:
            numbers = []
        if len(numbers) not in (2, 3) or any(math.isnan(x) for x in numbers):
            raise FitError(f"parameter {spec!r}: give NAME=LOW:HIGH or NAME=LOW:HIGH:START, each a number "
                           "(decimal or scientific notation; a bound may be inf)")
        if len(numbers) == 3 and not math.isfinite(numbers[2]):
            raise FitError(f"parameter {spec!r}: the start {parts[2]!r} must be a finite number")
        try:
            variables = tuple(system.resolve({name: numbers[0]}))
        except ValueError as exc:
            raise FitError(str(exc)) from None
        lower, upper = numbers[0], numbers[1]
        start = numbers[2] if len(numbers) == 3 else system.value_of(parameter_set, {}, variables[0])
        if not lower < upper:
            raise FitError(f"parameter {name}: lower bound {lower!r} must be below the upper {upper!r}")
        if start is None or not lower <= start <= upper:
            raise FitError(f"parameter {name}: start {start!r} is outside its bounds [{lower!r}, {upper!r}]")
        for value in (start, lower, upper):      # run's checks: type, declared bounds, inert
            try:
                check_variant(system, parameter_set, dict.fromkeys(variables, value))
            except ValueError as exc:
                raise FitError(f"parameter {name}: {exc}") from None
        taken = next((q for q in out if set(q.variables) & set(variables)), None)
        if taken is not None:
            raise FitError(f"--param {name} and --param {taken.name} both set "
                           f"{sorted(set(taken.variables) & set(variables))[0]}: give each variable once")
        out.append(Parameter(name, variables, lower, upper, float(start)))
    return out


def record_run(ssp, parameter_set: str, values: dict, columns: list[str], path, stop_time: float | None = None,
               times: np.ndarray | None = None, noise: dict | None = None, seed: int = 0) -> Path:
    """A record made by the FMUs: the run of ``parameter_set`` with ``values`` (names as ``-v``),
    the ``columns`` at ``times`` (default the run's; linear interpolation), with Gaussian ``noise``
    {column: sigma}, as a CSV at ``path`` (synthetic records: tests, the bench, the report)."""
    from cosim.master import simulate
    from cosim.results import write_csv
    r = simulate(ssp, parameter_set, start_values=as_system(ssp).resolve(values), stop_time=stop_time)
    t = r["time"] if times is None else np.asarray(times, float)
    rec = np.zeros(len(t), dtype=[(c, "f8") for c in ["time", *columns]])
    rec["time"] = t
    rng = np.random.default_rng(seed)
    for c in columns:
        rec[c] = np.interp(t, r["time"], r[c]) + (rng.normal(0.0, noise[c], len(t)) if noise else 0.0)
    return write_csv(rec, path)


# ----------------------------------------------------------------------------- the model
@dataclass(frozen=True)
class Problem:
    """What one evaluation needs (picklable: the workers rebuild nothing else)."""
    ssp: str
    parameter_set: str
    parameters: tuple[Parameter, ...]
    times: np.ndarray
    columns: tuple[str, ...]
    stop_time: float


def model_outputs(problem: Problem, x: np.ndarray) -> np.ndarray | None:
    """The model's recorded columns at the record's times for parameters ``x`` (None where the
    model fails there: a blow-up is a failed evaluation, not a crash)."""
    return _outputs_and_warnings(problem, x)[0]


def _outputs_and_warnings(problem: Problem, x: np.ndarray) -> tuple[np.ndarray | None, list[str]]:
    """model_outputs, and what the run warned of (cosim.batch keeps both)."""
    from cosim.batch import run_batch
    values = {v: float(xi) for p, xi in zip(problem.parameters, x) for v in p.variables}
    run = run_batch(problem.ssp, [values], problem.parameter_set, problem.columns, problem.stop_time)[0]
    if run.status != "ok":
        return None, [f"the run fails: {run.error}"]
    t = run.signals["time"]
    return np.column_stack([np.interp(problem.times, t, run.signals[c]) for c in problem.columns]), run.warnings


def _evaluate(args) -> np.ndarray | None:
    problem, x = args
    return model_outputs(problem, x)


class BudgetSpent(Exception):
    """The next model runs would pass the fit's --max-evaluations (raised with the count so far)."""


class Evaluator:
    """Model outputs for many parameter vectors: in this process, or in a pool of workers (the
    sweep's kind, studies.sweep.pool.LocalPool: spawned, dying with this process, a worker's
    death one SimulationError); :meth:`on` gives the same workers another problem (a stage of
    the fit), counted together."""

    def __init__(self, problem: Problem, workers: int = 1, pool: Executor | None = None,
                 counter: list | None = None, budget: float = math.inf):
        self.problem = problem
        #: model runs the evaluator may make, of every stage together (BudgetSpent past it)
        self.budget = budget
        self._local = LocalPool(workers) if pool is None and workers > 1 else None
        self._pool: Executor | None = self._local.executor if self._local is not None else pool
        self._counter = counter if counter is not None else [0]

    @property
    def count(self) -> int:
        """Model runs so far, of every stage."""
        return self._counter[0]

    def on(self, problem: Problem) -> Evaluator:
        """The same workers, count and budget on another problem."""
        return Evaluator(problem, pool=self._pool, counter=self._counter, budget=self.budget)

    def __call__(self, xs: list[np.ndarray]) -> list[np.ndarray | None]:
        if self._counter[0] + len(xs) > self.budget:
            raise BudgetSpent(self._counter[0])
        self._counter[0] += len(xs)
        if self._pool is None:
            return [model_outputs(self.problem, x) for x in xs]
        try:
            return list(self._pool.map(_evaluate, [(self.problem, x) for x in xs]))
        except BrokenProcessPool:
            raise SimulationError(f"a fit worker process died (an FMU crashed it, or the system killed it, e.g. out "
                                  f"of memory) while it ran the model at one of {len(xs)} parameter vectors: run "
                                  "the fit with --workers 1 to see which") from None

    def count_run(self) -> None:
        """Count a run made outside the evaluator (the run at the estimate, in this process)."""
        if self._counter[0] + 1 > self.budget:
            raise BudgetSpent(self._counter[0])
        self._counter[0] += 1

    def close(self):
        """Stop the workers (of the evaluator that started them)."""
        if self._local is not None:
            self._local.close()


def weighted(y: np.ndarray | None, record: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """The residual vector (y - record) / sigma, flattened; FAILED_RESIDUAL where y is None."""
    if y is None:
        return np.full(record.size, FAILED_RESIDUAL)
    return ((y - record) / sigma).ravel()


def jacobian(evaluate: Evaluator, x: np.ndarray, record: np.ndarray, sigma: np.ndarray,
             lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Central differences (error O(step^2): at a point of symmetry, c_t = c_n, one-sided
    differences leave O(step) of the second-order terms in a direction the record does not
    see), two runs per parameter, all at once (in parallel where there are workers); a
    parameter at a bound takes the one-sided difference inside."""
    steps = FD_STEP * np.maximum(np.abs(x), 1e-8)
    up = np.minimum(x + steps, upper)
    down = np.maximum(x - steps, lower)
    p, eye = len(x), np.eye(len(x))
    runs = evaluate([x + eye[j] * (up[j] - x[j]) for j in range(p)] + [x + eye[j] * (down[j] - x[j]) for j in range(p)])
    r = [weighted(y, record, sigma) for y in runs]
    return np.column_stack([(r[j] - r[p + j]) / (up[j] - down[j]) for j in range(p)])


def identifiability(J: np.ndarray, x: np.ndarray, names: list[str]) -> dict:
    """Rank, scaled condition number and, past the limit, the undeterminable combination."""
    S = J * x[np.newaxis, :]
    s, vt = np.linalg.svd(S, full_matrices=False)[1:]
    tol = s[0] * len(x) * 1e-10 if s[0] > 0 else 0.0
    rank = int(np.sum(s > tol))
    condition = float(s[0] / s[-1]) if s[-1] > 0 else math.inf
    v = vt[-1] / vt[-1][np.argmax(np.abs(vt[-1]))]          # the largest coefficient 1
    terms = [(c, n) for c, n in zip(v, names) if abs(c) > 0.05]
    combination = " ".join(f"{'+' if c >= 0 else '-'} {'' if abs(abs(c) - 1) < 5e-4 else f'{abs(c):.3g} '}{n}"
                           for c, n in terms).lstrip("+ ")
    return {"rank": rank, "parameters": len(x), "condition": condition, "singular_values": s.tolist(),
            "ok": rank == len(x) and condition <= IDENTIFIABILITY_LIMIT,
            "combination": f"{combination} (relative changes)"}


# ----------------------------------------------------------------------------- the fit
@dataclass
class FitResult:
    """The estimates and what they rest on."""
    names: list[str]
    estimates: np.ndarray
    standard_errors: np.ndarray
    correlations: np.ndarray
    sigma: dict[str, float]             # each column's noise: given or estimated
    residual_rms: dict[str, float]      # each column's residual at the solution, in its unit
    identifiability: dict
    converged: bool
    message: str
    evaluations: int
    record: Record
    problem: Problem
    fitted: np.ndarray                  # the model's columns at the record's times
    at_bound: dict[str, str] = field(default_factory=dict)   # parameter -> "lower" / "upper" bound it sits on
    #: the re-weighted solves, and how far the last one moved the estimate, per parameter, in
    #: its standard errors (it stops once the weights settle: far below 1 at convergence)
    reweightings: int = 0
    last_change: list[float] = field(default_factory=list)
    wall_s: float = 0.0
    #: {column: the residuals' checks} (studies.fit_diagnostics: correlation, chi^2, no noise)
    diagnostics: dict = field(default_factory=dict)

    def interval(self, level: float = 1.96) -> np.ndarray:
        """The 95 % intervals (estimate -+ 1.96 standard errors), one row per parameter."""
        return np.column_stack([self.estimates - level * self.standard_errors,
                                self.estimates + level * self.standard_errors])


def _stop_time(system, record: Record) -> float:
    """The run's stop: the record's last time, up to the archive's next communication point."""
    h, t0 = system.experiment.step_size, system.experiment.start_time
    return t0 + math.ceil((record.time[-1] - t0) / h - 1e-9) * h


class _Residuals:
    """least_squares' fun and jac, sharing the evaluation at the current point."""

    def __init__(self, evaluate: Evaluator, data: np.ndarray, sigma: np.ndarray, bounds):
        self.evaluate, self.data, self.sigma, self.bounds = evaluate, data, sigma, bounds
        self._x: np.ndarray | None = None
        self._r = np.zeros(0)
        #: (cost, x) of the lowest cost evaluated (where a spent budget stops the stage)
        self.best: tuple[float, np.ndarray] | None = None

    def fun(self, x: np.ndarray) -> np.ndarray:
        if self._x is None or not np.array_equal(x, self._x):
            self._x, self._r = x.copy(), weighted(self.evaluate([x])[0], self.data, self.sigma)
            cost = float(self._r @ self._r)
            if self.best is None or cost < self.best[0]:
                self.best = (cost, self._x)
        return self._r

    def jac(self, x: np.ndarray) -> np.ndarray:
        return jacobian(self.evaluate, x, self.data, self.sigma, *self.bounds)


def _staged_solve(problem, system, record, evaluate, data, scale, bounds, x0, max_evaluations, reserve) -> tuple:
    """The least-squares solve on growing horizons of the record (horizons), each starting at
    the last one's estimate: (x, status, message); status 0 where the budget ran out."""
    from scipy.optimize import least_squares
    x, status, message = x0, 1, ""
    for horizon in horizons(record.time):
        stage = _stage(problem, horizon, system)
        staged = _Residuals(evaluate.on(stage), data[record.time <= horizon + 1e-12], scale, bounds)
        try:
            res = least_squares(staged.fun, x, jac=staged.jac, bounds=bounds, method="trf",
                                x_scale=np.where(x0 != 0, np.abs(x0), 1.0), xtol=1e-14, ftol=1e-14,
                                gtol=1e-14, max_nfev=max_evaluations)
        except BudgetSpent as spent:
            x = staged.best[1] if staged.best is not None else x
            return x, 0, (f"stopped at the {horizon:g} s horizon after {spent.args[0]} model runs: "
                          f"--max-evaluations {max_evaluations} (every model run counted, the "
                          f"Jacobians' and the result's {reserve} included)")
        x, status, message = res.x, res.status, str(res.message)
    return x, status, message


def fit(ssp, record_path, specs: list[str], parameter_set: str | None = None, sigmas: dict | None = None,
        workers: int = 1, force: bool = False, max_evaluations: int = 2000,
        columns: list[str] | None = None, reweight: bool = True) -> FitResult:
    """Estimate the parameters ``specs`` (``NAME=LOW:HIGH[:START]``) from the record (see the
    module docstring). FitError for a record or parameter that cannot be used, or for
    parameters the record cannot determine (unless ``force``). ``reweight`` False keeps the
    first solve's weights (the signals' spread) for the estimate: the ablation of the
    re-weighting, for the evidence's coverage study, not for use."""
    started = time.perf_counter()
    system = as_system(ssp)
    parameter_set = parameter_set or system.default_set
    record = read_record(record_path, system, system.experiment.stop_time, columns, parameter_set)
    stop = _stop_time(system, record)
    params = parse_parameters(system, parameter_set, specs)
    problem = Problem(str(system.path), parameter_set, tuple(params), record.time, tuple(record.columns), stop)
    data = np.column_stack(list(record.columns.values()))
    given = sigmas or {}
    scale = _noise_scale(given, record)
    lower, upper = np.array([p.lower for p in params]), np.array([p.upper for p in params])
    x0 = np.array([p.start for p in params])
    names = [p.name for p in params]
    p = len(params)
    # every model run counts: the identifiability check's Jacobian (2p), the optimiser's
    # residuals and Jacobians, and, kept back for the result, the run at the estimate and the
    # covariance's Jacobian (2p + 1)
    reserve, least = 2 * p + 1, 4 * p + 1
    if max_evaluations < least:
        raise FitError(f"--max-evaluations {max_evaluations}: a fit of {p} parameter{'s' * (p > 1)} takes at "
                       f"least {least} model runs (the identifiability check's {2 * p}, the result's {reserve})")
    evaluate = Evaluator(problem, workers, budget=max_evaluations - reserve)
    try:
        residuals = _Residuals(evaluate, data, scale, (lower, upper))
        ident = identifiability(residuals.jac(x0), x0, names)
        if not ident["ok"] and not force:
            raise FitError(f"the record cannot determine {ident['combination']}: scaled condition number "
                           f"{ident['condition']:.3g} (limit {IDENTIFIABILITY_LIMIT:g}), rank {ident['rank']} of "
                           f"{ident['parameters']}; record other signals, fix a parameter, or give --force")
        x, status, message = _staged_solve(problem, system, record, evaluate, data, scale, (lower, upper), x0,
                                           max_evaluations, reserve)
        moves: list[np.ndarray] = []
        if reweight and status > 0 and len(given) < len(record.columns):
            x, status, message, scale = _reweighted(x, evaluate.on(problem), data, scale, given, record,
                                                    (lower, upper), x0, max_evaluations, moves)
        evaluate.budget += reserve
        result = _result(x, status, message, residuals, evaluate.on(problem), problem, record, names, given, ident)
        result.reweightings = len(moves)
        result.last_change = (np.abs(moves[-1]) / np.where(result.standard_errors > 0, result.standard_errors,
                                                           np.inf)).tolist() if moves else []
        result.wall_s = time.perf_counter() - started
        return result
    finally:
        evaluate.close()


#: re-weightings of the estimate at most (each re-solves with the noise the last one's
#: residuals estimate), and the relative change of every column's noise that ends them
REWEIGHTINGS, REWEIGHT_TOLERANCE = 8, 1e-5


def _reweighted(x, evaluate, data, scale, given, record, bounds, x0, max_evaluations, moves):
    """The estimate of the noise-weighted least squares (iteratively re-weighted): the columns
    whose noise is not given are weighed by the rms of their residuals at the last estimate,
    and the fit solved again from it, until every column's noise changes by less than
    REWEIGHT_TOLERANCE. The covariance (J^T J)^-1 at the end is then that of the estimator
    used: weighted by the noise, not by the spread of the signals the first solve started from
    (with those weights the estimates scattered up to twice their reported standard errors)."""
    from scipy.optimize import least_squares
    status, message = 1, ""
    for _ in range(REWEIGHTINGS):
        residuals = _Residuals(evaluate, data, scale, bounds)
        rms = np.sqrt(np.mean((residuals.fun(x).reshape(data.shape) * scale) ** 2, axis=0))
        sigma = np.array([given.get(c, max(r, QUIET)) for c, r in zip(record.columns, rms)])
        if np.all(np.abs(sigma / scale - 1.0) < REWEIGHT_TOLERANCE):
            break
        scale = sigma
        staged = _Residuals(evaluate, data, scale, bounds)
        try:
            res = least_squares(staged.fun, x, jac=staged.jac, bounds=bounds, method="trf",
                                x_scale=np.where(x0 != 0, np.abs(x0), 1.0), xtol=1e-14, ftol=1e-14,
                                gtol=1e-14, max_nfev=max_evaluations)
        except BudgetSpent as spent:
            return (staged.best[1] if staged.best is not None else x), 0, (
                f"stopped re-weighting after {spent.args[0]} model runs: --max-evaluations {max_evaluations}"), scale
        moves.append(res.x - x)                    # how far this solve moved the estimate
        x, status, message = res.x, res.status, str(res.message)
    return x, status, message, scale


def _noise_scale(given: dict, record: Record) -> np.ndarray:
    """Each fitted column's scale: its given noise (a finite number > 0, of a fitted column:
    FitError naming it otherwise), else its spread."""
    for column, value in given.items():
        check_noise(f"sigma of {column} = {value!r}", value)
    unfitted = [c for c in given if c not in record.columns]
    if unfitted:
        raise FitError(f"--sigma {unfitted[0]}: the column is not fitted (the fitted columns: "
                       f"{', '.join(record.columns)})")
    return np.array([given.get(c, max(float(np.std(v)), QUIET)) for c, v in record.columns.items()])


#: the first horizon of the continuation [s]: a quarter of the paper's gait cycle (2.1 s), short
#: enough that the gait's phase cannot drift far from the record's at a start 50 % off (2 s
#: did not: docs/fitting.md's example ended in another minimum)
FIRST_HORIZON = 0.5


def horizons(t: np.ndarray) -> list[float]:
    """The fit's horizons: FIRST_HORIZON, doubling, up to the record's end (continuation: over
    a short horizon the residual is near its linearisation; each stage starts at the previous
    stage's estimate, so the long record's many local minima - a gait a cycle out of phase - are
    not reached from a start far off)."""
    out, h = [], FIRST_HORIZON
    while t[0] + h < t[-1]:
        out.append(t[0] + h)
        h *= 2.0
    return [*out, float(t[-1])]


def _stage(problem: Problem, horizon: float, system) -> Problem:
    """The problem up to ``horizon``: the record's samples until then, the run to the next point."""
    keep = problem.times <= horizon + 1e-12
    h, t0 = system.experiment.step_size, system.experiment.start_time
    stop = t0 + math.ceil((horizon - t0) / h - 1e-9) * h
    return Problem(problem.ssp, problem.parameter_set, problem.parameters, problem.times[keep],
                   problem.columns, stop)


def _result(x, status, message, residuals, evaluate, problem, record, names, given, ident) -> FitResult:
    """Re-weight by the estimated noise, and the covariance at the solution (``status`` > 0:
    the optimiser converged)."""
    evaluate.count_run()
    y, said = _outputs_and_warnings(problem, x)             # the estimate's own run, in this process
    record.notes += [f"the run at the estimate warns: {w}" for w in said]
    data = residuals.data
    if y is None:
        raise FitError(f"the model fails at the last estimate {dict(zip(names, x.tolist()))}")
    rms = np.sqrt(np.mean((y - data) ** 2, axis=0))
    sigma = np.array([given.get(c, max(r, QUIET)) for c, r in zip(record.columns, rms)])   # the weights used
    J = jacobian(evaluate, x, data, sigma, *residuals.bounds)
    cov = np.linalg.pinv(J.T @ J)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    corr = cov / np.outer(np.where(se > 0, se, 1.0), np.where(se > 0, se, 1.0))
    at_bound = active_bounds(names, x, *residuals.bounds)
    said = [f"{name} = {float(x[names.index(name)]):.9g} sits on its {side} bound: its interval assumes a "
            "minimum inside the bounds and is not valid for it; widen the bound, or fix the parameter"
            for name, side in at_bound.items()]
    # the residuals' checks: of a converged fit only (an estimate the budget stopped says nothing)
    checks = diagnostics(data - y, data, list(record.columns), given, len(names)) if status > 0 else {}
    for text in said + residual_notes(checks):
        record.notes.append(text)
        warnings.warn(text, UserWarning, stacklevel=2)
    return FitResult(names, x, se, corr, dict(zip(record.columns, sigma.tolist())),
                     dict(zip(record.columns, rms.tolist())), ident, bool(status > 0), message,
                     evaluate.count, record, problem, y, at_bound, diagnostics=checks)


def active_bounds(names: list[str], x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> dict[str, str]:
    """{parameter: "lower" or "upper"} of the estimates that sit on a bound (within 1e-9 of the
    bounds' span, or of the bound itself where the other is infinite)."""
    out = {}
    for name, xi, lo, hi in zip(names, x, lower, upper):
        span = hi - lo if np.isfinite(hi - lo) else max(abs(lo) if np.isfinite(lo) else 0.0,
                                                          abs(hi) if np.isfinite(hi) else 0.0, 1.0)
        if np.isfinite(lo) and xi - lo <= 1e-9 * span:
            out[name] = "lower"
        elif np.isfinite(hi) and hi - xi <= 1e-9 * span:
            out[name] = "upper"
    return out


# ----------------------------------------------------------------------------- outputs
def summary_lines(result: FitResult) -> list[str]:
    """The estimates, intervals, correlations and residuals as Markdown."""
    lines = ["| parameter | estimate | standard error | 95 % interval |", "|---|---|---|---|"]
    for name, x, se, (lo, hi) in zip(result.names, result.estimates, result.standard_errors, result.interval()):
        side = result.at_bound.get(name)
        shown = f"not valid: at its {side} bound" if side else f"{lo:.6g} .. {hi:.6g}"
        lines.append(f"| `{name}` | {x:.9g} | {se:.3g} | {shown} |")
    lines += ["", "Correlations: " + "; ".join(
        f"{a} ~ {b}: {result.correlations[i, j]:+.3f}" for i, a in enumerate(result.names)
        for j, b in enumerate(result.names) if j > i) if len(result.names) > 1 else "", "",
        "| column | residual rms | noise sigma used | lag-1 autocorrelation (independent: within) |",
        "|---|---|---|---|"]
    lines += [f"| `{c}` | {result.residual_rms[c]:.3g} | {result.sigma[c]:.3g} | "
              + (f"{d['lag1']:+.3f} (+-{d['lag1_limit']:.3f})" if (d := result.diagnostics.get(c)) else "")
              + " |" for c in result.residual_rms]
    ident = result.identifiability
    lines += ["", f"Identifiability at the start: rank {ident['rank']} of {ident['parameters']}, scaled "
              f"condition number {ident['condition']:.3g}; {result.evaluations} model runs, "
              f"{result.reweightings} re-weighted solves" + (
                  f" (the last moved the estimates by at most {max(result.last_change):.2g} standard errors)"
                  if result.last_change else "") + "; "
              f"{'converged' if result.converged else 'did not converge'}: {result.message.rstrip('.')}."]
    return lines + [f"Note: {n}" for n in result.record.notes]


def figure(result: FitResult, path: Path) -> Path:
    """Each recorded column and the fitted model's, against time."""
    from .plots import pyplot, save_figure
    plt = pyplot()
    n = len(result.record.columns)
    fig, axes = plt.subplots(n, 1, figsize=(8, 1.9 * n + 0.6), sharex=True, squeeze=False, layout="constrained")
    for j, (ax, (name, values)) in enumerate(zip(axes[:, 0], result.record.columns.items())):
        ax.plot(result.record.time, values, ".", ms=2, color="0.4", label="recorded")
        ax.plot(result.record.time, result.fitted[:, j], "-", lw=1, color="tab:red", label="fitted")
        ax.set_ylabel(name, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    return save_figure(fig, path)


def write_outputs(result: FitResult, out: Path) -> list[Path]:
    """fit.md, fit.json, fit.png and fit.ssv (the set with the estimates: a ParameterSet the
    archives accept) in ``out``, each written atomically."""
    from fmu_framework.atomic import write_text

    from .sweep.resolve import variant_ssv
    out.mkdir(parents=True, exist_ok=True)
    system = as_system(result.problem.ssp)
    values = {v: float(x) for p, x in zip(result.problem.parameters, result.estimates) for v in p.variables}
    ssv = variant_ssv("fit", system.set_values(result.problem.parameter_set), values, system.parameter_types())
    data = {"parameters": result.names, "estimates": result.estimates.tolist(),
            "standard_errors": result.standard_errors.tolist(), "correlations": result.correlations.tolist(),
            "at_bound": result.at_bound,
            "sigma": result.sigma, "residual_rms": result.residual_rms, "identifiability": result.identifiability,
            "converged": result.converged, "message": result.message, "evaluations": result.evaluations,
            "reweightings": result.reweightings, "last_change_in_standard_errors": result.last_change,
            "wall_s": result.wall_s, "residual_diagnostics": result.diagnostics}
    text = "\n".join(summary_lines(result)) + "\n"
    return [write_text(out / "fit.md", lambda f: f.write(text)),
            write_text(out / "fit.json", lambda f: json.dump(data, f, indent=1)),
            write_text(out / "fit.ssv", lambda f: f.write(ssv), binary=True),
            figure(result, out / "fit.png")]


def create_command_parser(parser):
    """``fit``: estimate parameters from a recorded CSV (see :mod:`studies.fit`)."""
    parser.add_argument("ssp", help="the archive whose set produced the record (build/system.ssp)")
    parser.add_argument("--record", required=True, help="the recorded CSV: time, then any of the archive's outputs")
    parser.add_argument("--set", dest="parameter_set", default=None, help="the archive's set (default: its default)")
    parser.add_argument("--param", action=AppendOnce, required=True, metavar="NAME=LOW:HIGH[:START]",
                        help="a parameter to estimate, its bounds and start (default start: the set's value); "
                             "a bare per-link name ties every link (plant.c_t), plant.m[3] is one link")
    parser.add_argument("--column", action=AppendOnce, default=None, metavar="COLUMN",
                        help="a record column to fit (default: every column of the record)")
    parser.add_argument("--sigma", action=AppendOnce, default=None, metavar="COLUMN=VALUE",
                        help="a column's noise (its unit; default: estimated from the residuals)")
    parser.add_argument("--workers", type=positive_int, default=1,
                        help="processes for the finite differences (default 1)")
    parser.add_argument("--force", action="store_true", help="fit even what the record cannot determine")
    parser.add_argument("--max-evaluations", type=positive_int, default=2000,
                        help="model runs the fit may make in all: the identifiability check's, the "
                             "optimiser's residuals and Jacobians, the result's (default 2000)")
    parser.add_argument("--out", default="build/fit", help="folder of fit.md, fit.json, fit.png, fit.ssv")
    parser.set_defaults(execute=_execute)


def check_noise(where: str, value) -> None:
    """FitError at ``where`` unless ``value`` is a noise: a finite number > 0."""
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise FitError(f"{where}: a noise must be a finite number > 0")


def parse_sigmas(items: list[str]) -> dict[str, float]:
    """{column: sigma} of ``--sigma COLUMN=VALUE`` items: a finite number > 0, each column once;
    FitError naming the item otherwise."""
    sigmas: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise FitError(f"--sigma {item!r}: give COLUMN=VALUE")
        try:
            value = read_number(text, finite=True)
        except ValueError as exc:
            raise FitError(f"--sigma {item!r}: {exc}") from None
        check_noise(f"--sigma {item!r}", value)
        if name in sigmas:
            raise FitError(f"--sigma {name} is given twice ({sigmas[name]!r} and {value!r}): give it once")
        sigmas[name] = value
    return sigmas


def _execute(args):
    sigmas = parse_sigmas(args.sigma or [])
    for option, value in (("--workers", args.workers), ("--max-evaluations", args.max_evaluations)):
        if value < 1:
            raise FitError(f"{option} {value}: it must be a whole number >= 1")
    result = fit(args.ssp, args.record, args.param, args.parameter_set, sigmas, args.workers, args.force,
                 args.max_evaluations, args.column)
    print("\n".join(summary_lines(result)))
    if not result.converged:
        raise FitError(f"the fit did not converge: {result.message}; last estimate "
                       + ", ".join(f"{n}={x:.9g}" for n, x in zip(result.names, result.estimates)))
    files = write_outputs(result, Path(args.out))
    print("written: " + ", ".join(str(f) for f in files))
    return 0

