"""The catalogue of experiments: the parameter sets of each archive, what each runs, and the
tuned gains (``sets`` for system.ssp, ``paths`` for path_following.ssp). The system description
(ssp.wiring) binds them into the archives; nothing here knows about SSP."""
