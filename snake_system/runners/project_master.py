"""The project master (cosim.master) as runners: Gauss-Seidel and Jacobi."""
from __future__ import annotations

from .registry import register


def _master(algorithm):
    def run(package, parameter_set, step_size, stop_time):
        from cosim.master import simulate
        r = simulate(package, parameter_set, step_size=step_size, stop_time=stop_time,
                     algorithm=algorithm, reuse=False)     # its folder goes with the run
        return {k: r[k] for k in r.dtype.names or ()}
    return run


register("master", "project master (Gauss-Seidel)", "gauss-seidel")(_master("gauss-seidel"))


register("master-jacobi", "project master (Jacobi)", "jacobi")(_master("jacobi"))
