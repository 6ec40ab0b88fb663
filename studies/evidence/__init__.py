"""The evidence: every figure the README and docs state, measured by one command
(``snake-cosim evidence``, ``make evidence``) into one committed file, ``docs/evidence.json``,
from which the docs are rendered (studies.docs).

``catalogue`` declares the probes and their records, ``accuracies``, ``timings`` and
``study_results`` the tiers' measurements, ``store`` the file and the provenance of a record,
``run`` the command.
"""
