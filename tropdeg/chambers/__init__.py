"""Degree chambers: deg X_[u] as a piecewise-linear function of u (Corollary 4.5).

- :mod:`~tropdeg.chambers.polytope`: Chow polytopes Ch(X) with completeness certificates, whose
  support function is the one-parameter degree (Theorem 3.2);
- :mod:`~tropdeg.chambers.landscape`: sweeps of families u(p, q) and their linear pieces.
"""
