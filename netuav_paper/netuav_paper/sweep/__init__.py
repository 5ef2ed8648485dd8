"""Parameter sweeps on Dask distributed: study files, keyed tasks, a resumable results table, reports.

``scripts/sweep.sh STUDY.yaml`` (:mod:`.cli`) parses a study (:mod:`.study`)
into keyed tasks (:mod:`.tasks`), runs them on a local or remote Dask
cluster (:mod:`.runner`), streams each result to ``results.csv`` and its JSON
(:mod:`.table`) and writes plots and ``report.md`` (:mod:`.report`).
``scripts/reproduce.sh`` runs on the same runner.
"""
