"""The online stage: fill the template from data, eliminate, read the action matrix (Sect. 5.1).

For a batch of kernels T (eq. (26)'s null-space bases K, or an elimination's T(C),
:mod:`tropdeg.solvers.formulation`) the coefficients of the generators in Φ are computed
(:mod:`tropdeg.solvers.expand`) and scattered into the template [A_E A_R | A_B] (s rows,
s ≥ |E| + |R|).  Eliminating [A_E A_R] (LU with partial pivoting; least squares for a
tall template) gives, in its last |R| rows, the normal forms r ≡ −Z_r · B of the
reducible monomials r = a·b.  The action matrix M_a has the columns NF(a·b_j) in B, so
that for a solution p the vector v = (b(p))_b satisfies M_aᵀ v = a(p) v (Stickelberger's
theorem, [35, Thm 2.6]); the unknowns are read off its eigenvectors as ratios v_{t_l b} /
v_b, Φ from them, and m = T Φ.  A redundant solving set (|B| > deg X_[u]) has spurious
eigenvectors; the deg X_[u] points of smallest residual are kept.

:func:`online` gives the :class:`Online` stage of a template, its derived arrays computed
once and kept in the template's cache; the C kernel (:mod:`tropdeg.solvers.native`) runs
the same steps where it is built.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from tropdeg.errors import SolverError
from tropdeg.solvers import native
from tropdeg.solvers.colpiv import Permissible, eligible
from tropdeg.solvers.expand import Expander, PolyEval
from tropdeg.solvers.problem import Problem
from tropdeg.solvers.template import Template

__all__ = ["Online", "online", "refine", "relative_residuals", "unit_phase"]


def online(tpl: Template) -> Online:
    """The online stage of ``tpl`` (derived once, cached in ``tpl.cache``)."""
    stage = tpl.cache.get("online")
    if stage is None:
        stage = tpl.cache["online"] = Online(tpl)
    return stage


class Online:
    """What the online stage derives from a template, and the solving itself."""

    def __init__(self, tpl: Template) -> None:
        self.tpl = tpl
        self.problem = tpl.problem
        self.formulation = tpl.formulation
        self.n = tpl.n
        self.rows = tpl.rows
        self.excessive = tpl.excessive
        self.reducible = tpl.reducible
        self.basis = tpl.basis
        self.action = tpl.action
        self.sign = tpl.sign
        self.e_rank = tpl.e_rank
        self.redundant = tpl.redundant
        self.shape = tpl.shape

    # ---- derived data ------------------------------------------------------------

    @cached_property
    def used(self) -> tuple[int, ...]:
        """The generators that some row multiplies (the others take no part online)."""
        return tuple(sorted({i for i, _ in self.rows}))

    @cached_property
    def expander(self) -> Expander:
        """The substitution (26) for the used generators, in the order of :attr:`used`."""
        return Expander([self.problem.generators[i] for i in self.used], self.formulation.k)

    @cached_property
    def evaluator(self) -> PolyEval:
        """Values and Jacobians of all generators of I(X_[u]), for :func:`refine`.

        All of them, not only the template's: at special points (x33 = 0, as when both
        optical axes meet) the template's generators alone can have a singular Jacobian.
        """
        return PolyEval(self.problem.generators, len(self.problem.variables))

    @cached_property
    def _refine_program(self) -> native.RefineProgram:
        """The generators of I(X_[u]) compiled for the C refinement, its indices checked."""
        return native.RefineProgram.compile(self.problem.generators, len(self.problem.variables))

    def refine(
        self, kernel: np.ndarray, which: np.ndarray, start: np.ndarray, steps: int
    ) -> np.ndarray:
        """:func:`refine` of points ``start`` (P, N+1) of the instances ``which`` (P,).

        Real kernels and points are refined by the C kernel where it is built (the same
        steps, but a point stops after a step below 1e-10 relative to max(1, |γ|): near a
        regular solution the next one would be of the order of its square, below rounding),
        complex ones in numpy.
        """
        if not np.iscomplexobj(kernel) and not np.iscomplexobj(start):
            lib = native.library()
            if lib is not None:
                return native.refine_real(lib, self._refine_program, kernel, which, start, steps)
        return refine(self.evaluator, kernel[which], start[:, None, :], steps)[:, 0, :]

    @cached_property
    def residual_evaluator(self) -> PolyEval:
        """Values of all generators of I(X_[u]), for the residuals."""
        return residual_evaluator(self.problem)

    @cached_property
    def _fill(self) -> tuple[np.ndarray, np.ndarray]:
        """Flat positions in the template, stored column by column (the transpose of the C
        array, as LAPACK wants it), and flat sources in the coefficient vector.

        The coefficient of the slot α of a generator (a monomial in Φ) lands in the column of
        the monomial μ + Σ_l α_l β_l in t; for an elimination several slots can land in one
        column, and their coefficients add up (a position can repeat).
        """
        columns = list(self.excessive) + list(self.reducible) + list(self.basis)
        index = {m: j for j, m in enumerate(columns)}
        offsets = np.cumsum([0] + [len(s) for s in self.expander.slots])
        where = {g: a for a, g in enumerate(self.used)}
        beta = np.array(self.formulation.exponents, dtype=np.int64).reshape(-1, self.n)
        in_t = [
            [tuple(int(x) for x in row) for row in np.asarray(slots, dtype=np.int64) @ beta]
            for slots in self.expander.slots
        ]
        pos, src = [], []
        for r, (g, mu) in enumerate(self.rows):
            i = where[g]
            for a, alpha in enumerate(in_t[i]):
                m = tuple(x + y for x, y in zip(mu, alpha, strict=True))
                j = index.get(m)
                if j is not None:
                    pos.append(j * len(self.rows) + r)
                    src.append(int(offsets[i]) + a)
        return np.array(pos, dtype=np.intp), np.array(src, dtype=np.intp)

    @cached_property
    def _fill_unique(self) -> bool:
        """Whether every position of :attr:`_fill` occurs once (a plain scatter suffices)."""
        pos, _ = self._fill
        return len(np.unique(pos)) == len(pos)

    @cached_property
    def _program(self) -> native.Program:
        """The template compiled for the C kernel, its indices checked."""
        program = native.Program.compile(self)
        program.check()
        return program

    @cached_property
    def _action(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(basis targets, basis sources, reducible targets, reducible rows) of M_a."""
        bindex = {b: i for i, b in enumerate(self.basis)}
        rindex = {r: i for i, r in enumerate(self.reducible)}
        unit = tuple(self.sign if i == self.action else 0 for i in range(self.n))
        in_b_j, in_b_i, in_r_j, in_r_q = [], [], [], []
        for j, b in enumerate(self.basis):
            t = tuple(x + y for x, y in zip(b, unit, strict=True))
            if t in bindex:
                in_b_j.append(j)
                in_b_i.append(bindex[t])
            else:
                in_r_j.append(j)
                in_r_q.append(rindex[t])
        return (
            np.array(in_b_j, dtype=np.intp),
            np.array(in_b_i, dtype=np.intp),
            np.array(in_r_j, dtype=np.intp),
            np.array(in_r_q, dtype=np.intp),
        )

    @cached_property
    def _extract(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """For each unknown t_l the pairs (b, t_l·b) of basis monomials, as two index arrays."""
        bindex = {b: i for i, b in enumerate(self.basis)}
        out = []
        for j in range(self.n):
            unit = tuple(1 if i == j else 0 for i in range(self.n))
            src, dst = [], []
            for b, i in bindex.items():
                t = tuple(x + y for x, y in zip(b, unit, strict=True))
                if t in bindex:
                    src.append(i)
                    dst.append(bindex[t])
            out.append((np.array(src, dtype=np.intp), np.array(dst, dtype=np.intp)))
        return out

    @cached_property
    def _extract_flat(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """:attr:`_extract` concatenated, with the start of each γ_l (None if one is empty)."""
        if any(len(src) == 0 for src, _ in self._extract):
            return None
        starts = np.cumsum([0] + [len(src) for src, _ in self._extract[:-1]])
        return (
            np.concatenate([src for src, _ in self._extract]),
            np.concatenate([dst for _, dst in self._extract]),
            starts.astype(np.intp),
        )

    # ---- solving --------------------------------------------------------------------------

    def kernels(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The matrices T (B, N+1, k) of the formulation for constraint matrices C
        (B, d, N+1), and a flag where C gives none (rank-deficient C or singular C_Z)."""
        if self.formulation.kind == "nullspace":
            from tropdeg.solvers import camera as cam

            return cam.null_space(c)
        return self.formulation.kernels(c)

    def solve_constraints(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points m (B, deg, N+1), the failure flags and orthonormal null-space bases K of
        C (for :func:`refine`), for constraint matrices C (B, d, N+1)."""
        from tropdeg.solvers import camera as cam

        kernel, deficient = cam.null_space(c)
        if self.formulation.kind == "nullspace":
            t, singular = kernel, deficient
        else:
            t, singular = self.formulation.kernels(c)
        m, failed = self.solve_kernels(t)
        failed = failed | deficient | singular
        m[failed] = np.nan
        return m, failed, kernel

    def solve_kernels(
        self, kernel: np.ndarray, method: str | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Points m (B, |B|, N+1) of X_[u] ∩ L for null-space bases (B, N+1, k), and a flag.

        ``method``: ``"lu"``, ``"qr"`` or ``"colpiv"`` (:mod:`tropdeg.solvers.colpiv`);
        None, the template's own (:attr:`Template.elimination`).
        Each point is divided by its entry of largest modulus (:func:`unit_phase`).
        ``failed[b]`` is True where the leading block is singular or the eigenvectors are not
        finite; those rows of m are NaN (never a guess).
        """
        if method is None:
            method = self.tpl.elimination
        if self.e_rank < 0 and method == "lu" and kernel.dtype in (np.float64, np.complex128):
            lib = native.library()
            if lib is not None:
                m, failed = native.run(lib, self._program, kernel)
                if self.redundant:
                    m = self._best(m)
                    failed = failed | ~np.isfinite(m).all(axis=(1, 2))
                    m[failed] = np.nan
                return m, failed
        batch = kernel.shape[0]
        s = len(self.rows)
        # a chunk of instances whose templates take about 16 MB, so that they stay in cache
        chunk = max(1, int(2e6 // (s * self.shape[1])))
        if batch > chunk:
            parts = [
                self.solve_kernels(kernel[a : a + chunk], method) for a in range(0, batch, chunk)
            ]
            return (
                np.concatenate([m for m, _ in parts], axis=0),
                np.concatenate([f for _, f in parts], axis=0),
            )
        if method == "colpiv":
            return self._solve_colpiv(kernel)
        nb = len(self.basis)
        act, failed = self._action_matrices(kernel, method)
        bad = ~np.all(np.isfinite(act.reshape(batch, -1)), axis=1)
        failed |= bad
        act[failed] = np.eye(nb)
        _, vecs = np.linalg.eig(act)
        # γ_l = Σ_b conj(v_b) v_{γ_l b} / Σ_b |v_b|² over the pairs b, γ_l·b in B: the ratio
        # v_{γ_l}/v_1 weighted towards the largest entries of the eigenvector
        gammas = np.empty((batch, self.n, nb), dtype=np.result_type(vecs.dtype, np.complex128))
        with np.errstate(divide="ignore", invalid="ignore"):
            flat = self._extract_flat
            if flat is not None:
                src, dst, starts = flat
                vs = vecs[:, src, :]
                num = np.add.reduceat(vs.conj() * vecs[:, dst, :], starts, axis=1)
                den = np.add.reduceat(vs.real**2 + vs.imag**2, starts, axis=1)
                gammas[...] = num / den
            else:
                for j, (src, dst) in enumerate(self._extract):
                    vs, vd = vecs[:, src, :], vecs[:, dst, :]
                    gammas[:, j, :] = np.sum(vs.conj() * vd, axis=1) / np.sum(
                        np.abs(vs) ** 2, axis=1
                    )
        phi = self._phi(gammas)
        m = unit_phase(np.einsum("bjl,bls->bsj", kernel.astype(phi.dtype), phi))
        if self.redundant:  # spurious eigenvectors may give no point: keep the best deg
            m = self._best(m)
        bad = ~np.all(np.isfinite(m.reshape(batch, -1)), axis=1)
        failed |= bad
        m[failed] = np.nan
        return m, failed

    @np.errstate(invalid="ignore", over="ignore")
    def _phi(self, t: np.ndarray) -> np.ndarray:
        """Φ (B, k, S) from the unknowns t (B, n, S): Φ_l = t^{β_l}, the chart 1 last."""
        out = np.ones((t.shape[0], self.formulation.k, t.shape[2]), dtype=t.dtype)
        for col, beta in enumerate(self.formulation.exponents):
            for var, power in enumerate(beta):
                if power:
                    out[:, col, :] *= t[:, var, :] ** power
        return out

    def _best(self, m: np.ndarray) -> np.ndarray:
        """Of a redundant solving set's |B| points per instance, the deg X_[u] with the
        smallest residuals in I(X_[u]) (the others are spurious eigenvectors)."""
        with np.errstate(all="ignore"):
            res = relative_residuals(self.problem, m, self.residual_evaluator)
        res = np.where(np.isfinite(res), res, np.inf)
        order = np.argsort(res, axis=1, kind="stable")[:, : self.problem.n_solutions]
        return np.take_along_axis(m, order[..., None], axis=1)

    def _filled(self, kernel: np.ndarray) -> np.ndarray:
        """The transposed templates (B, s + |B|, s) of the kernels (B, N+1, k), columns in
        the order E | R | B: expand (26), scatter the coefficients (:attr:`_fill`)."""
        batch, s = kernel.shape[0], len(self.rows)
        coefs = np.concatenate(self.expander.expand(kernel), axis=1)
        pos, src = self._fill
        dtype = np.result_type(kernel.dtype, np.float64)
        width = self.shape[1]
        tf = np.zeros((batch, width * s), dtype=dtype)
        if self._fill_unique:
            tf[:, pos] = coefs[:, src]
        else:
            for b in range(batch):
                np.add.at(tf[b], pos, coefs[b, src])
        return tf.reshape(batch, width, s)

    @cached_property
    def permissible(self) -> Permissible:
        """The columns reordered E | R | P for the column-pivoted elimination
        (:mod:`tropdeg.solvers.colpiv`); a :class:`SolverError` if the template has none."""
        why = eligible(self.tpl)
        if why:
            raise SolverError(
                f"column pivoting cannot run on the template of {self.problem.name}: {why}"
            )
        return Permissible(self.tpl)

    def _solve_colpiv(self, kernel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`solve_kernels` by the column-pivoted elimination (:mod:`~tropdeg.solvers.
        colpiv`): the basis chosen per instance, the unknowns read from all of P."""
        perm = self.permissible
        batch = kernel.shape[0]
        act, nf, failed = perm.normal_forms(self._filled(kernel))
        failed |= ~np.all(np.isfinite(act.reshape(batch, -1)), axis=1)
        nsol = act.shape[1]
        act[failed] = np.eye(nsol)
        _, vecs = np.linalg.eig(act)
        vp = nf.astype(vecs.dtype) @ vecs  # (B, |P|, N): every permissible monomial
        src, dst, starts = perm.extract
        with np.errstate(divide="ignore", invalid="ignore"):
            vs = vp[:, src, :]
            num = np.add.reduceat(vs.conj() * vp[:, dst, :], starts, axis=1)
            den = np.add.reduceat(vs.real**2 + vs.imag**2, starts, axis=1)
            gammas = num / den
        phi = self._phi(gammas)
        m = unit_phase(np.einsum("bjl,bls->bsj", kernel.astype(phi.dtype), phi))
        failed |= ~np.all(np.isfinite(m.reshape(batch, -1)), axis=1)
        m[failed] = np.nan
        return m, failed

    def _action_matrices(self, kernel: np.ndarray, method: str) -> tuple[np.ndarray, np.ndarray]:
        """The transposed action matrices M_aᵀ (B, |B|, |B|) in numpy, and a failure flag.

        The same steps as the C kernel (:mod:`tropdeg.solvers.native`): expand, fill, solve
        [A_E A_R] Z = A_B for the last |R| rows of Z, and set M_a from them.
        """
        batch, s, nb = kernel.shape[0], len(self.rows), len(self.basis)
        dtype = np.result_type(kernel.dtype, np.float64)
        tf = self._filled(kernel)
        t = np.swapaxes(tf, 1, 2)
        failed = np.zeros(batch, dtype=bool)
        nr = len(self.reducible)
        m_lead = len(self.excessive) + nr
        if self.e_rank < 0 and (s > m_lead or (method != "qr" and s >= LU_ROWS)):
            # one LAPACK getrf per instance; a tall template (s > |E| + |R|) always so
            zr = _lu_reducible(tf, m_lead, nr, failed)
        else:
            if self.e_rank >= 0:
                # E has dependent columns: its left null space (|R| columns) from an SVD
                ne = len(self.excessive)
                u, _, _ = np.linalg.svd(t[:, :, :ne], full_matrices=True)
                w = np.swapaxes(u[:, :, self.e_rank :], 1, 2).conj() @ t[:, :, ne:]
                lead, rhs = w[:, :, :nr], w[:, :, nr:]
            elif method == "qr":
                # eliminate E by an orthogonal projection, then solve the R block (|R| × |R|)
                q, _ = np.linalg.qr(t[:, :, : s - nr], mode="complete")
                w = np.swapaxes(q[:, :, s - nr :], 1, 2).conj() @ t[:, :, s - nr :]
                lead, rhs = w[:, :, :nr], w[:, :, nr:]
            else:
                lead, rhs = t[:, :, :s], t[:, :, s:]
            try:
                z = np.linalg.solve(lead, rhs)
            except np.linalg.LinAlgError:
                z = np.full((batch, lead.shape[1], nb), np.nan, dtype=dtype)
                for b in range(batch):
                    try:
                        z[b] = np.linalg.solve(lead[b], rhs[b])
                    except np.linalg.LinAlgError:
                        failed[b] = True
            zr = z[:, z.shape[1] - nr :, :]
        bj, bi, rj, rq = self._action
        m_act = np.zeros((batch, nb, nb), dtype=dtype)
        m_act[:, bi, bj] = 1.0
        m_act[:, :, rj] = -np.swapaxes(zr[:, rq, :], 1, 2)
        return np.swapaxes(m_act, 1, 2), failed


def unit_phase(m: np.ndarray) -> np.ndarray:
    """Points m (..., N+1) divided by their entry of largest modulus (NaN rows stay NaN).

    The result has max_j |m_j| = 1, and that entry is 1: phase and scale are fixed.
    """
    size = m.real**2 + m.imag**2 if np.iscomplexobj(m) else m**2
    size[np.isnan(size)] = -1.0
    top = np.take_along_axis(m, np.argmax(size, axis=-1)[..., None], axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return m / top


LU_ROWS = 40
"""From this many template rows on, the leading block is eliminated by one LAPACK getrf per
instance on [A_E A_R | A_B] (see :func:`_lu_reducible`); below it, by stacked solves."""


def _lu_reducible(tf: np.ndarray, m: int, nr: int, failed: np.ndarray) -> np.ndarray:
    """The last |R| rows of Z = [A_E A_R]⁻¹ A_B for transposed templates tf (B, w, s), the
    first m = |E| + |R| columns eliminated (s ≥ m rows; s > m for a tall template).

    One LU with partial pivoting of the whole template (LAPACK getrf): its first m steps are
    the elimination of [A_E A_R], with the same pivots as the C kernel's, choosing among all
    s rows; the rows m − |R| … m − 1 of U then hold U₂₂ (the trailing |R| × |R| block of the
    leading part) and (L⁻¹ P A_B)₂, and Z_R = U₂₂⁻¹ (L⁻¹ P A_B)₂ (getrs would back-substitute
    all m rows).  Sets ``failed`` where a pivot of the first m columns is exactly zero.
    """
    from scipy.linalg import get_lapack_funcs

    batch = tf.shape[0]
    getrf, trtrs = get_lapack_funcs(("getrf", "trtrs"), (tf,))
    nb = tf.shape[1] - m
    zr = np.full((batch, nr, nb), np.nan, dtype=tf.dtype)
    lo = m - nr
    # tf[b].T is the template in Fortran order: getrf factors it in place, without a copy
    for b in range(batch):
        lu, _, info = getrf(tf[b].T, overwrite_a=1)
        if 0 < info <= m:
            failed[b] = True
            continue
        z, info = trtrs(lu[lo:m, lo:m], lu[lo:m, m:])
        if info != 0:
            failed[b] = True
            continue
        zr[b] = z
    return zr


def refine(evaluator: PolyEval, kernel: np.ndarray, m: np.ndarray, steps: int = 2) -> np.ndarray:
    """Gauss–Newton steps on g_i(K (γ, 1)) = 0 in the unknowns γ, from the points m.

    m (B, S, N+1) → γ by least squares in the orthonormal basis K (B, N+1, k), in the chart
    γ_k = 1; each step solves (JᴴJ) δ = −Jᴴ g with J = ∇g(m) K_{:, :k−1} (stacked normal
    equations) over all generators of I(X_[u]).  Points whose residual does not decrease are
    returned unchanged.
    """
    n = kernel.shape[2] - 1
    kh = np.swapaxes(kernel.conj(), 1, 2)
    coords = np.einsum("blj,bsj->bsl", kh, m)
    with np.errstate(divide="ignore", invalid="ignore"):
        gam = coords[..., :n] / coords[..., n:]
    kk = kernel[:, None, :, :n]
    eye = np.eye(n)

    def point(g: np.ndarray) -> np.ndarray:
        return np.einsum("bjl,bsl->bsj", kernel[:, :, :n], g) + kernel[:, None, :, n]

    start = point(gam)
    val, jac = evaluator.jacobian(start)
    val0 = np.abs(val).max(axis=-1)
    for step in range(steps):
        jg = jac @ kk  # (B, S, G, n)
        jh = np.swapaxes(jg.conj(), -1, -2)
        a = jh @ jg
        rhs = -(jh @ val[..., None])
        a = a + 1e-14 * np.abs(np.trace(a, axis1=-2, axis2=-1))[..., None, None] * eye
        with np.errstate(all="ignore"):
            # a singular system stops its own point only (δ = 0), as in the C kernel
            singular = ~np.isfinite(a).all(axis=(-1, -2)) | (np.linalg.det(a) == 0)
            a[singular], rhs[singular] = eye, 0.0
            delta = np.linalg.solve(a, rhs)[..., 0]
        gam = gam + np.where(np.isfinite(delta), delta, 0)
        if step + 1 < steps:
            val, jac = evaluator.jacobian(point(gam))
    cur = point(gam)
    with np.errstate(all="ignore"):
        val1 = np.abs(evaluator.values(cur)).max(axis=-1)
        better = np.isfinite(val1) & (val1 < val0)
    return np.where(better[..., None], cur, m)


def relative_residuals(
    problem: Problem, m: np.ndarray, evaluator: PolyEval | None = None
) -> np.ndarray:
    """max_i |g_i(m)| / ‖g_i‖₁ at m scaled to max_j |m_j| = 1, per point.

    The generators g_i of I(X_[u]) are those of Theorem 3.10; ``m`` has shape (..., N+1).
    The residual is scale-invariant in m and bounded by 1.
    """
    ev = evaluator if evaluator is not None else residual_evaluator(problem)
    size = np.abs(m).max(axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        values = np.abs(ev.values(m / size))
    return (values / ev.norms).max(axis=-1)


def residual_evaluator(problem: Problem) -> PolyEval:
    """A :class:`PolyEval` of all generators of I(X_[u]), with their ℓ¹ norms."""
    ev = PolyEval(problem.generators, len(problem.variables))
    ev.norms = np.array([sum(abs(float(c)) for c, _ in g) for g in problem.generators])
    return ev
