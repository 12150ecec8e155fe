"""The algebraic side: Gröbner bases, Chow points and linear sections.

- :mod:`~tropdeg.algebra.ideals`: the ideal of X_[u] (Theorem 3.10, Lemma 3.7) and its
  iteration along Proposition 4.2;
- :mod:`~tropdeg.algebra.chow`: Chow points of initial monomial ideals (Theorem 3.2);
- :mod:`~tropdeg.algebra.section`: the finite-field count of a random linear section.

These are tropdeg's cross-checks of the tropical engine, and the input of the minimal
solvers of :mod:`tropdeg.solvers`.
"""
