"""Cached tropical fans trop(X) of the built-in models, one gzip-compressed cache file each.

Regenerate them with ``python scripts/compute_fans.py`` (``--rewrite`` re-encodes them in the
current format without gfan); see :mod:`tropdeg.tropical.cache` for the format.
"""
