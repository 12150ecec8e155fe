"""Tropical varieties trop(X) as weighted fans, and their cache.

- :mod:`~tropdeg.tropical.fan`: weighted fans with an explicit min/max convention, faces,
  lattices, balancing, gfan's text format;
- :mod:`~tropdeg.tropical.cache`: cached fans with provenance, checksums and atomic writes;
- :mod:`~tropdeg.tropical.variety`: trop(X) of a model, from the cache or computed with gfan;
- :mod:`~tropdeg.tropical.puiseux`: points over Puiseux series, gfan's starting cones.
"""
