"""Cached tropical fans trop(X) of the built-in models, one gzip-compressed JSON file each.

Regenerate them with ``python scripts/compute_fans.py``; see :mod:`tropdeg.tropical.cache` for the format.
"""
