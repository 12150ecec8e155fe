/* The body of the online kernel for one scalar type; included by _online.c once for double
 * and once for double complex.  Needs SCALAR (the type), SIZE (a pivot size: |x| or
 * |Re x| + |Im x|), FINITE, EIGEN (the eigenvector step for that type) and NAME (the
 * function). */

CLONES int NAME(int64_t batch, int64_t width, int64_t k, const SCALAR *kernel,
         /* the monomials of the generators, level by level (see _online.c) */
         int64_t n_nodes, const int64_t *node_deg, const int64_t *node_parent,
         const int64_t *node_var, const int64_t *node_off, const int64_t *msize,
         const int64_t *up, const int64_t *up_off,
         /* the generators: coefficient c of node q added at offset out of the coefficients */
         int64_t n_terms, const int64_t *term_out, const int64_t *term_node,
         const SCALAR *term_coef, int64_t n_coef,
         /* the template s × w (row-major): A[fill_pos[t]] = coefficient fill_src[t] */
         int64_t n_fill, const int64_t *fill_pos, const int64_t *fill_src, int64_t s, int64_t w,
         int64_t nr,
         /* the transposed action matrix: rows act_row[t] = -(normal form of reducible
          * act_red[t]); entries act_one_row[t], act_one_col[t] = 1 */
         int64_t n_red, const int64_t *act_row, const int64_t *act_red, int64_t n_one,
         const int64_t *act_one_row, const int64_t *act_one_col,
         /* the eigenvectors: geev (LAPACK's, or NULL for act only), the pairs (b, γ_l b) of
          * basis monomials for each γ_l (ex_src, ex_dst from ex_start[l] to ex_start[l + 1]) */
         const void *geev, int64_t n_gamma, const int64_t *ex_src, const int64_t *ex_dst,
         const int64_t *ex_start,
         /* scratch: buf (node_off[n_nodes]), coef (n_coef), a (s*w), z (nr*(w-s)), mat
          * (nb*nb), rows, lo and hi (s), eig (EIG_SCRATCH(nb) doubles) */
         SCALAR *buf, SCALAR *coef, SCALAR *a, SCALAR *z, SCALAR *mat, SCALAR **rows,
         int64_t *lo, int64_t *hi, double *eig,
         /* out: act (batch × nb × nb, M_a^T row-major, or NULL), points (batch × nb × width,
          * or NULL), failed (batch) */
         SCALAR *act, double complex *points, uint8_t *failed) {
    const int64_t nb = w - s, first_r = s - nr;
    for (int64_t b = 0; b < batch; b++) {
        const SCALAR *K = kernel + b * width * k;
        double complex *pts = points ? points + b * nb * width : NULL;
        /* 1. the coefficients in γ of every monomial: its parent's times one linear form */
        for (int64_t q = 0; q < n_nodes; q++) {
            SCALAR *dst = buf + node_off[q];
            const SCALAR *lin = K + node_var[q] * k;
            int64_t d = node_deg[q];
            if (d == 1) {
                for (int64_t c = 0; c < k; c++) dst[c] = lin[c];
                continue;
            }
            const SCALAR *par = buf + node_off[node_parent[q]];
            const int64_t *table = up + up_off[d];
            for (int64_t t = 0; t < msize[d]; t++) dst[t] = 0;
            for (int64_t t = 0; t < msize[d - 1]; t++) {
                SCALAR v = par[t];
                if (v == 0) continue;
                const int64_t *u = table + t * k;
                for (int64_t c = 0; c < k; c++) dst[u[c]] += v * lin[c];
            }
        }
        /* 2. the coefficients of the generators */
        for (int64_t i = 0; i < n_coef; i++) coef[i] = 0;
        for (int64_t t = 0; t < n_terms; t++) {
            int64_t q = term_node[t], m = msize[node_deg[q]];
            const SCALAR *src = buf + node_off[q];
            SCALAR *dst = coef + term_out[t], c = term_coef[t];
            for (int64_t j = 0; j < m; j++) dst[j] += c * src[j];
        }
        /* 3. the template */
        for (int64_t i = 0; i < s * w; i++) a[i] = 0;
        for (int64_t t = 0; t < n_fill; t++) a[fill_pos[t]] = coef[fill_src[t]];
        for (int64_t i = 0; i < s; i++) {
            SCALAR *r = rows[i] = a + i * w;
            int64_t h = w - 1, l = 0;
            while (h >= 0 && r[h] == 0) h--;
            while (l < h && r[l] == 0) l++;
            lo[i] = l, hi[i] = h;
        }
        /* 4. LU with partial pivoting of [A_E A_R | A_B], skipping exact zeros.  The rows
         * below the pivot are zero left of column col, so those with a non-zero entry in it
         * are those whose first non-zero entry lo[i] is col; each is updated only over the
         * pivot row's non-zero span [lo, hi] */
        int bad = 0;
        for (int64_t col = 0; col < s; col++) {
            int64_t best = -1;
            double size = 0;
            for (int64_t i = col; i < s; i++) {
                if (lo[i] != col) continue;
                double v = SIZE(rows[i][col]);
                if (v > size) size = v, best = i;
            }
            if (best < 0) {
                bad = 1;
                break;
            }
            SCALAR *p = rows[best];
            int64_t hp = hi[best];
            rows[best] = rows[col], hi[best] = hi[col], lo[best] = lo[col];
            rows[col] = p, hi[col] = hp, lo[col] = col;
            int64_t j0 = col + 1;
            while (j0 <= hp && p[j0] == 0) j0++;
            SCALAR inv = 1 / p[col];
            for (int64_t i = col + 1; i < s; i++) {
                if (lo[i] != col) continue;
                SCALAR *r = rows[i];
                SCALAR f = r[col] * inv;
                r[col] = 0;
                for (int64_t j = j0; j <= hp; j++) r[j] -= f * p[j];
                if (hp > hi[i]) hi[i] = hp;
                int64_t l = col + 1;
                while (l < hi[i] && r[l] == 0) l++;
                lo[i] = l;
            }
        }
        if (bad) {
            failed[b] = 1;
            if (pts)
                for (int64_t i = 0; i < nb * width; i++) pts[i] = NAN;
            continue;
        }
        /* 5. the last |R| rows of Z = [A_E A_R]^-1 A_B: back substitution in U's trailing
         * |R| × |R| block (the rows above it are not needed) */
        for (int64_t i = s - 1; i >= first_r; i--) {
            const SCALAR *r = rows[i];
            SCALAR *zi = z + (i - first_r) * nb;
            for (int64_t c = 0; c < nb; c++) zi[c] = r[s + c];
            for (int64_t j = i + 1; j < s; j++) {
                SCALAR u = r[j];
                if (u == 0) continue;
                const SCALAR *zj = z + (j - first_r) * nb;
                for (int64_t c = 0; c < nb; c++) zi[c] -= u * zj[c];
            }
            SCALAR inv = 1 / r[i];
            for (int64_t c = 0; c < nb; c++) zi[c] *= inv;
        }
        /* 6. M_a^T, column-major (as LAPACK reads it): the unit rows of the monomials that
         * stay in B, the normal forms of the others */
        for (int64_t i = 0; i < nb * nb; i++) mat[i] = 0;
        for (int64_t t = 0; t < n_one; t++) mat[act_one_col[t] * nb + act_one_row[t]] = 1;
        for (int64_t t = 0; t < n_red; t++) {
            const SCALAR *src = z + act_red[t] * nb;
            for (int64_t c = 0; c < nb; c++) mat[c * nb + act_row[t]] = -src[c];
        }
        if (act) {
            SCALAR *out = act + b * nb * nb;
            for (int64_t r = 0; r < nb; r++)
                for (int64_t c = 0; c < nb; c++) out[r * nb + c] = mat[c * nb + r];
        }
        int finite = 1;
        for (int64_t i = 0; i < nb * nb; i++) finite &= FINITE(mat[i]);
        /* 7. the eigenvectors v of M_a^T and the points m = K (γ, 1) */
        failed[b] = !finite;
        if (pts) {
            if (finite)
                failed[b] = EIGEN(nb, mat, geev, eig, n_gamma, ex_src, ex_dst, ex_start, K,
                                  width, k, pts);
            if (failed[b])
                for (int64_t i = 0; i < nb * width; i++) pts[i] = NAN;
        }
    }
    return 0;
}
