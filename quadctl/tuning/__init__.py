"""``quadctl tune``: any registered controller's gains tuned by Optuna on stated conditions.

Modules: ``space`` (knobs from a gains dataclass, or declared), ``conditions`` (training and held-out
flights), ``objective`` (weighted ESI, torque roughness, the guard), ``flights`` (the Dask pool of
``quadctl montecarlo``), ``study`` (the seeded, resumable Optuna study in SQLite), ``gainsfile`` (the
winner as a ``--gains`` file), ``evaluate`` (held-out scores), ``rank`` (the fair ranking), ``cli``.
docs/tuning.md says what each choice is and why.
"""
