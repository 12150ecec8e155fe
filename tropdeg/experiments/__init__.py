"""Experiments of Section 5.2: synthetic scenes, real-root statistics, certified counts.

- :mod:`tropdeg.experiments.scenes` — the seeded scene generator (three scenarios);
- :mod:`tropdeg.experiments.runner` — chunked, resumable runs on local processes or Dask;
- :mod:`tropdeg.experiments.report` — Tables 5–10 beside the paper's, with total-variation
  distances;
- :mod:`tropdeg.experiments.certified` — exact real-root counts with msolve.

The library modules import numpy only; pyarrow, dask and msolve are imported where they are
used.
"""
