"""The fast engine: the face-by-face pivoting of :mod:`tropdeg.intersection`, batched in numpy.

The walk is the same as in the exact engine — V(G) from the points of V(F) on the facets of G,
then breadth-first along the edges of P_G = {A_G z ≥ ξ} that stay in relint G — but all faces
of one dimension, and all vertices of one breadth-first round, are processed together as
stacks of small integer matrices.

Exactness does not rest on floating point.  Every quantity is an integer computed in int64:
for a tie set T, det A_T and the adjugate adj A_T (rounded from a floating-point inverse and
then *verified* by the exact identity A_T · adj A_T = det · I), the vertex z = adj·ξ_T / det,
the slacks det·(A z − ξ), the facet values of z and the edge rates.  Ratio tests compare
rationals s/q; floating point only proposes the minimum, which is certified when the runner-up
is larger by a relative margin far above the rounding error, and is otherwise decided with
Python integers.  Any int64 overflow is detected (each product is recomputed in floating
point and must agree to within rounding); an overflow, or a failed verification, raises
:class:`Unsupported` and the caller falls back to the exact rational engine.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from tropdeg.config import Configuration
from tropdeg.fan import Fan

Int = np.int64
# ξ must stay below this so that slacks det·(Az − ξ) fit comfortably in int64.
XI_BOUND = 2**31
# Relative margin beyond which a floating-point comparison of two ratios is certain.
MARGIN = 1e-9


class Unsupported(Exception):
    """The int64 fast path cannot certify this computation; use the exact engine."""


class NotGenericBatch(Exception):
    """ξ is not generic (an exact tie); the caller draws another ξ."""


@dataclass
class _Level:
    """The faces of one dimension, stacked: A_G (R × m) and facet functionals H_G (f × m)."""

    a: np.ndarray  # (faces, R, m) int64
    h: np.ndarray  # (faces, f_max, m) int64, zero rows padded
    facets: np.ndarray  # (faces, f_max) facet indices one level down, −1 padded
    basis: np.ndarray  # (faces, g, n) int64: B_G, rows spanning the face

    def __post_init__(self) -> None:
        self.a_bound = _bound(self.a)
        self.h_bound = _bound(self.h)
        self.b_bound = _bound(self.basis)


def _bound(a: np.ndarray) -> int:
    return int(np.abs(a).max()) if a.size else 0


def _exact_matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The batched product in Python integers (object arrays): exact, slower."""
    return np.matmul(a.astype(object), b.astype(object))


def _matmul(a: np.ndarray, b: np.ndarray, a_bound: int | None = None) -> np.ndarray:
    """Exact int64 batched product.

    |Σ_k a_ik b_kj| ≤ K · max|a| · max|b|; when that could exceed 2^62 the product is taken
    in Python integers, and refused (Unsupported) if the result does not fit in int64.
    ``a_bound`` is a known bound on |a| (saves a pass over a large gathered array).
    """
    if a.shape[-1] * (_bound(a) if a_bound is None else a_bound) * _bound(b) < 2**62:
        return np.matmul(a, b)
    exact = _exact_matmul(a, b)
    if exact.size and int(np.abs(exact).max()) >= 2**62:
        raise Unsupported("an int64 product overflows")
    return exact.astype(Int)


def _matmul_sign(a: np.ndarray, b: np.ndarray, a_bound: int | None = None) -> np.ndarray:
    """The exact signs of a batched integer product (int64 when safe, else Python ints)."""
    if a.shape[-1] * (_bound(a) if a_bound is None else a_bound) * _bound(b) < 2**62:
        return np.sign(np.matmul(a, b))
    return np.sign(_exact_matmul(a, b)).astype(np.int64)


class Engine:
    """One count: the fan (min convention), the configuration and the translate ξ."""

    def __init__(self, fan: Fan, config: Configuration, xi: Sequence[int]) -> None:
        if max(xi) >= XI_BOUND or min(xi) < 0:
            raise Unsupported("ξ out of range for the int64 engine")
        self.rows = config.N + 1
        self.r = config.r
        coords = np.array(config.coordinate_index, dtype=np.int64)
        exps = np.array(config.exponents, dtype=Int).reshape(self.rows, self.r)
        self.coords, self.exps = coords, exps
        self.xi = np.array(xi, dtype=Int)
        lineality = np.array(fan.lineality, dtype=Int).reshape(len(fan.lineality), fan.ambient_dim)
        rays = np.array(fan.rays, dtype=Int).reshape(len(fan.rays), fan.ambient_dim)
        self.levels: list[_Level] = []
        for lvl in fan.face_lattice().arrays:
            count = len(lvl)
            basis = np.concatenate(
                [np.broadcast_to(lineality, (count, *lineality.shape)), rays[lvl.basis]], axis=1
            )  # (F, g, n): the rows span the face
            a_w = basis[:, :, coords].transpose(0, 2, 1)  # (F, R, g): A_G = Φ·B_G^T
            a = np.concatenate([a_w, np.broadcast_to(exps, (count, *exps.shape))], axis=2)
            h_w = _matmul(lvl.normals, basis.transpose(0, 2, 1))  # (F, f_max, g)
            h = np.zeros((count, h_w.shape[1], a.shape[2]), dtype=Int)
            h[:, :, : h_w.shape[2]] = h_w
            self.levels.append(
                _Level(np.ascontiguousarray(a), h, lvl.facets, np.ascontiguousarray(basis))
            )

    def _apply(self, lvl: _Level, faces: np.ndarray, z: np.ndarray) -> np.ndarray:
        """A_G z for stacks of faces and columns z (k, m, c), without gathering A_G.

        A_G z = Φ(B_G^T z_w, z_s): the w-part moves to R^n, then each row (i, a) reads
        coordinate i and adds ⟨a, z_s⟩.
        """
        g = lvl.basis.shape[1]
        w = _matmul(lvl.basis[faces].transpose(0, 2, 1), z[:, :g], lvl.b_bound)  # (k, n, c)
        out = w[:, self.coords, :]
        if self.r:
            out = out + _matmul(self.exps[None], z[:, g:])
        if _bound(out) >= 2**62:
            raise Unsupported("int64 products could overflow")
        return out

    # ------------------------------------------------------------------ vertices

    def _vertices(self, lvl: _Level, faces: np.ndarray, ties: np.ndarray, whole: bool):
        """Solve the tie sets; keep those in relint G.  Returns the kept items' data."""
        m = ties.shape[1]
        mats = lvl.a[faces[:, None], ties]  # (k, m, m)
        fm = mats.astype(np.float64)
        det_f = np.linalg.det(fm)
        det = np.rint(det_f).astype(Int)
        # A singular tie set reached by a walk means Φ is not injective on span(G) × R^r (in
        # an injective face every walk ends at a basis); such a face contributes nothing.
        regular = det != 0
        if not regular.all():
            _verify_singular(mats[~regular])
            faces, ties, mats, fm, det, det_f = (
                faces[regular],
                ties[regular],
                mats[regular],
                fm[regular],
                det[regular],
                det_f[regular],
            )
        inv = np.linalg.inv(fm)
        adj = np.rint(inv * det_f[:, None, None]).astype(Int)
        eye = np.eye(m, dtype=Int)[None] * det[:, None, None]
        if not np.array_equal(_matmul(mats, adj, lvl.a_bound), eye):
            raise Unsupported("adjugate verification failed")
        sign = np.sign(det)
        det = det * sign
        adj = adj * sign[:, None, None]
        z = _matmul(adj, self.xi[ties][:, :, None])[:, :, 0]  # (k, m): z = adj ξ_T / det
        keep = np.ones(len(faces), dtype=bool)
        if not whole:
            hz = _matmul_sign(lvl.h[faces], z[:, :, None], lvl.h_bound)[:, :, 0]  # (k, f)
            mask = lvl.facets[faces] >= 0
            if np.any((hz == 0) & mask):
                raise NotGenericBatch("a point lies on a wall of the fan")
            keep = np.all((hz > 0) | ~mask, axis=1)
        az = self._apply(lvl, faces, z[:, :, None])[:, :, 0]
        if _bound(az) >= 2**61 or _bound(det) * XI_BOUND >= 2**61:
            raise Unsupported("slacks could overflow")
        slack = az - det[:, None] * self.xi[None, :]
        tied = np.zeros_like(slack, dtype=bool)
        np.put_along_axis(tied, ties, True, axis=1)
        if np.any(slack[tied] != 0):
            raise Unsupported("tie rows are not tight")
        if np.any((slack <= 0) & ~tied):
            if np.any((slack == 0) & ~tied):
                raise NotGenericBatch("degenerate vertex")
            raise Unsupported("infeasible vertex")
        return faces, ties, keep, det, adj, slack

    # ------------------------------------------------------------------ ratio tests

    @staticmethod
    def _ratio_test(slack: np.ndarray, rates: np.ndarray) -> np.ndarray:
        """For each (item, direction) the row j minimising slack_j / −rate_j.

        ``slack`` (k, R), ``rates`` (k, R, d); a positive factor common to an item's slacks
        (its determinant) does not change the minimiser.  Returns (k, d), −1 for a ray.
        Rows with rate ≥ 0 never block.  Ties are decided exactly; an exact tie raises.
        """
        blocking = rates < 0
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(
                blocking, slack[:, :, None].astype(np.float64) / (-rates.astype(np.float64)), np.inf
            )
        best = np.argmin(t, axis=1)  # (k, d)
        t_best = np.take_along_axis(t, best[:, None, :], axis=1)[:, 0, :]
        near = (t <= t_best[:, None, :] * (1 + MARGIN)) & blocking
        counts = near.sum(axis=1)
        result = np.where(np.isfinite(t_best), best, -1)
        for i, p in zip(*np.nonzero(counts > 1), strict=True):
            rows = np.nonzero(near[i, :, p])[0]
            winner, value = -1, None
            for j in rows:  # exact comparison of slack_j / −rate_j (denominator common)
                num, den = int(slack[i, j]), -int(rates[i, j, p])
                if value is None or num * value[1] < value[0] * den:
                    winner, value = int(j), (num, den)
                elif num * value[1] == value[0] * den:
                    raise NotGenericBatch("tie in a ratio test")
            result[i, p] = winner
        return result

    # ------------------------------------------------------------------ levels

    def run(
        self, start: tuple[int, ...], progress: Callable[[int, int], None] | None = None
    ) -> list[tuple[int, tuple[int, ...], int]]:
        """All (top face index, T, det in the face basis) with the point in relint σ."""
        n_levels = len(self.levels)
        # V of the lineality face (every vertex of P), then level by level upwards
        points = self._search(
            self.levels[0],
            np.zeros(1, dtype=np.int64),
            np.array([start], dtype=np.int64),
            whole=True,
        )
        for j, lvl in enumerate(self.levels[1:], start=2):
            if progress is not None:
                progress(j - 1, n_levels)
            faces, ties = self._enter(lvl, points)
            points = self._search(lvl, faces, ties, whole=False)
        if progress is not None:
            progress(n_levels, n_levels)
        faces, ties, det, _ = points
        return [
            (int(f), tuple(int(x) for x in t), int(d))
            for f, t, d in zip(faces, ties, det, strict=True)
        ]

    def _enter(self, lvl: _Level, points) -> tuple[np.ndarray, np.ndarray]:
        """Walk from the points of V(F) on each facet F of each face G into G."""
        p_faces, p_ties, p_det, p_slack = points
        if len(p_faces) == 0:
            return np.zeros(0, dtype=np.int64), np.zeros((0, lvl.a.shape[2]), dtype=np.int64)
        order = np.argsort(p_faces, kind="stable")
        p_faces, p_ties, p_det, p_slack = (
            p_faces[order],
            p_ties[order],
            p_det[order],
            p_slack[order],
        )
        starts = np.searchsorted(p_faces, np.arange(p_faces.max() + 2))
        m = lvl.a.shape[2]
        facets = lvl.facets
        valid = (facets >= 0) & (facets < len(starts) - 1)
        f_safe = np.where(valid, facets, 0)
        counts = np.where(
            valid, starts[np.minimum(f_safe + 1, len(starts) - 1)] - starts[f_safe], 0
        )
        g_idx, q_idx = np.nonzero(counts)
        if len(g_idx) == 0:
            return np.zeros(0, dtype=np.int64), np.zeros((0, m), dtype=np.int64)
        reps = counts[g_idx, q_idx]
        g_arr = np.repeat(g_idx, reps)
        q_arr = np.repeat(q_idx, reps)
        first = np.repeat(starts[facets[g_idx, q_idx]], reps)
        offset = np.arange(len(g_arr)) - np.repeat(np.cumsum(reps) - reps, reps)
        p_arr = first + offset
        ties = p_ties[p_arr]  # (k, m-1)
        # The edge direction d spans ker A_G[T] and points into G: solve [A_G[T]; h_F] d = e_m
        # for the facet functional h_F, i.e. d = last column of adj, oriented by det's sign.
        square = np.concatenate(
            [lvl.a[g_arr[:, None], ties], lvl.h[g_arr, q_arr][:, None, :]], axis=1
        )  # (k, m, m)
        fm = square.astype(np.float64)
        det_f = np.linalg.det(fm)
        det = np.rint(det_f).astype(Int)
        regular = det != 0
        if not regular.all():
            # h_F·d = 0 on the kernel: the edge runs in the wall (ξ not generic), or the tie
            # rows have rank < m − 1 (Φ not injective on span(G) × R^r: G contributes nothing)
            _verify_singular(square[~regular])
            ranks = np.linalg.matrix_rank(
                lvl.a[g_arr[~regular][:, None], ties[~regular]].astype(np.float64)
            )
            if np.any(ranks == m - 1):
                raise NotGenericBatch("an edge runs inside a wall")
            g_arr, p_arr, ties, square, fm, det, det_f = (
                g_arr[regular],
                p_arr[regular],
                ties[regular],
                square[regular],
                fm[regular],
                det[regular],
                det_f[regular],
            )
        d = np.rint(np.linalg.inv(fm)[:, :, -1] * det_f[:, None]).astype(Int)
        target = np.zeros((len(d), m), dtype=Int)
        target[:, -1] = det
        bound = max(lvl.a_bound, lvl.h_bound)
        if not np.array_equal(_matmul(square, d[:, :, None], bound)[:, :, 0], target):
            raise Unsupported("edge direction verification failed")
        d = d * np.sign(det)[:, None]
        rates = self._apply(lvl, g_arr, d[:, :, None])  # (k, R, 1)
        # slack at p is p_slack / p_det; the common positive factor does not change the order
        j_star = self._ratio_test(p_slack[p_arr], rates)[:, 0]
        hit = j_star >= 0
        new = np.concatenate([ties[hit], j_star[hit][:, None]], axis=1)
        return g_arr[hit], np.sort(new, axis=1)

    def _search(self, lvl: _Level, faces: np.ndarray, ties: np.ndarray, whole: bool):
        """Breadth-first search over the vertices of P_G in relint G, all faces at once."""
        m = lvl.a.shape[2]
        seen: set[bytes] = set()
        out_f, out_t, out_d, out_s = [], [], [], []

        def fresh(f: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            if len(f) == 0:
                return f, t
            keys = np.concatenate([f[:, None], t], axis=1)
            keys = np.unique(keys, axis=0)
            mask = np.array([k.tobytes() not in seen for k in keys], dtype=bool)
            keys = keys[mask]
            seen.update(k.tobytes() for k in keys)
            return keys[:, 0], keys[:, 1:]

        faces, ties = fresh(faces.astype(np.int64), ties.astype(np.int64))
        while len(faces):
            faces, ties, keep, det, adj, slack = self._vertices(lvl, faces, ties, whole)
            faces, ties, det, adj, slack = (
                faces[keep],
                ties[keep],
                det[keep],
                adj[keep],
                slack[keep],
            )
            out_f.append(faces)
            out_t.append(ties)
            out_d.append(det)
            out_s.append(slack)
            if len(faces) == 0:
                break
            rates = self._apply(lvl, faces, adj)  # (k, R, m): column p leaves ties[:, p]
            j_star = self._ratio_test(slack, rates)  # (k, m)
            i_idx, p_idx = np.nonzero(j_star >= 0)
            nxt = ties[i_idx].copy()
            nxt[np.arange(len(i_idx)), p_idx] = j_star[i_idx, p_idx]
            faces, ties = fresh(faces[i_idx], np.sort(nxt, axis=1))
        if not out_f:
            empty = np.zeros(0, dtype=np.int64)
            return empty, np.zeros((0, m), dtype=np.int64), empty, np.zeros((0, self.rows), Int)
        return (
            np.concatenate(out_f),
            np.concatenate(out_t),
            np.concatenate(out_d),
            np.concatenate(out_s),
        )


def _verify_singular(mats: np.ndarray) -> None:
    """Confirm exactly that tie sets whose float determinant rounds to 0 are singular."""
    import flint

    for mat in mats:
        m = mat.shape[0]
        if flint.fmpz_mat(m, m, [int(x) for x in mat.ravel()]).det() != 0:
            raise Unsupported("a determinant rounded to zero")
