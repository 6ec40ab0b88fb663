"""The snake as a co-simulated system: what spans its FMUs in a run, above the generic master.

* :mod:`.rules`: the run rules the master asks (cosim.rules): the adaptive integrator's budget,
  the sampled joint loop's bound, the FMUs' input uses, the body in a result's metadata;
* :mod:`.body`: the snake's parameters and links as an archive's set binds them;
* :mod:`.plots`: the body at an instant and the four panels of a closed-loop run;
* :mod:`.runners`: the same archive run in other FMI tools, their plant columns compared.
"""
