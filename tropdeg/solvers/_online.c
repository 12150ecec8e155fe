/* The online stage of an elimination-template solver (tropdeg/solvers/online.py) in C.
 *
 * Plain C, loaded with ctypes (tropdeg/solvers/native.py): no Python or numpy headers.  For
 * each instance (a null-space basis K of shape width × k, eq. (26) of the paper) it
 *   1. multiplies linear forms along the tree of monomials of the generators (each monomial
 *      of degree d is its parent of degree d - 1 times one coordinate m_j = K_j · γ): the
 *      coefficients in γ of every monomial, in the homogeneous order of
 *      tropdeg.solvers.expand.homogeneous_monomials (up maps a coefficient α of the parent
 *      and a variable c to the coefficient α + e_c);
 *   2. sums them into the coefficients of the generators;
 *   3. scatters those into the template [A_E A_R | A_B] (s × w, row-major);
 *   4. eliminates by LU with partial pivoting (the largest entry of the column, as LAPACK's
 *      getrf), skipping the exact zeros of the sparse template;
 *   5. back-substitutes the last |R| rows of Z = [A_E A_R]^-1 A_B only;
 *   6. writes the transposed action matrix M_a^T (|B| × |B|);
 *   7. takes its eigenvectors (LAPACK's dgeev or zgeev, from scipy) and the points m.
 * failed[b] = 1 where a pivot is exactly zero (a singular leading block), M_a^T or a point is
 * not finite, or LAPACK fails; the points of a failed instance are NaN.
 *
 * Node arrays: node q has degree node_deg[q], parent node node_parent[q] (degree d - 1),
 * variable node_var[q] and its msize[d] coefficients at buf + node_off[q]; nodes come in
 * increasing degree.  up + up_off[d] is the msize[d - 1] × k table of degree d.
 */
#include <complex.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>

/* The version of the calling convention below; tropdeg/solvers/native.py refuses any other. */
#define ABI 2
int tropdeg_online_abi(void) { return ABI; }

/* LAPACK's dgeev and zgeev with the C signatures of scipy.linalg.cython_lapack (whose function
 * pointers tropdeg/solvers/native.py passes in). */
typedef void dgeev_t(char *jobvl, char *jobvr, int *n, double *a, int *lda, double *wr,
                     double *wi, double *vl, int *ldvl, double *vr, int *ldvr, double *work,
                     int *lwork, int *info);
typedef void zgeev_t(char *jobvl, char *jobvr, int *n, double complex *a, int *lda,
                     double complex *w, double complex *vl, int *ldvl, double complex *vr,
                     int *ldvr, double complex *work, int *lwork, double *rwork, int *info);

/* The doubles of scratch that EIGEN needs for |B| = nb and k = n_gamma + 1 (LAPACK's work
 * space included). */
#define WORK(nb) (64 * (nb))
int64_t online_eig_scratch(int64_t nb, int64_t k) {
    return 6 * nb + 2 * nb * nb + 2 * WORK(nb) + 2 * k;
}

/* From an eigenvector v (nb) of M_a^T: γ_l = Σ conj(v_b) v_{γ_l b} / Σ |v_b|² over the pairs
 * (b, γ_l b) in B (the ratio v_{γ_l b} / v_b weighted towards the largest entries), and the
 * point m = K (γ_1, ..., γ_n, 1) (width). */
static void point(const double complex *v, int64_t n_gamma, const int64_t *ex_src,
                  const int64_t *ex_dst, const int64_t *ex_start, double complex *gamma) {
    for (int64_t l = 0; l < n_gamma; l++) {
        double complex num = 0;
        double den = 0;
        for (int64_t t = ex_start[l]; t < ex_start[l + 1]; t++) {
            double complex a = v[ex_src[t]];
            num += conj(a) * v[ex_dst[t]];
            den += creal(a) * creal(a) + cimag(a) * cimag(a);
        }
        gamma[l] = num / den;
    }
    gamma[n_gamma] = 1;
}

#define SCALAR double
#define SIZE(x) fabs(x)
#define FINITE(x) isfinite(x)
#define NAME online_real
#define EIGEN eigen_real
/* dgeev on M_a^T (column-major, overwritten); 1 if LAPACK fails or a point is not finite. */
static int eigen_real(int64_t nb, double *mat, const void *geev, double *eig, int64_t n_gamma,
                      const int64_t *ex_src, const int64_t *ex_dst, const int64_t *ex_start,
                      const double *K, int64_t width, int64_t k, double complex *pts) {
    double *wr = eig, *wi = wr + nb, *vr = wi + nb, *work = vr + nb * nb;
    double complex *v = (double complex *)(work + WORK(nb)), *gamma = v + nb;
    int n = (int)nb, lwork = WORK(nb), info = 0, one = 1;
    ((dgeev_t *)geev)("N", "V", &n, mat, &n, wr, wi, NULL, &one, vr, &n, work, &lwork, &info);
    if (info != 0) return 1;
    for (int64_t e = 0; e < nb; e++) {
        const double *re = vr + e * nb;
        if (wi[e] == 0) {
            for (int64_t c = 0; c < nb; c++) v[c] = re[c];
        } else {
            /* a conjugate pair: columns e, e + 1 hold the real and imaginary parts */
            int64_t first = wi[e] > 0 ? e : e - 1;
            double sign = wi[e] > 0 ? 1 : -1;
            const double *r0 = vr + first * nb, *i0 = r0 + nb;
            for (int64_t c = 0; c < nb; c++) v[c] = r0[c] + sign * I * i0[c];
        }
        point(v, n_gamma, ex_src, ex_dst, ex_start, gamma);
        double complex *m = pts + e * width;
        for (int64_t j = 0; j < width; j++) {
            double complex acc = 0;
            for (int64_t l = 0; l <= n_gamma; l++) acc += K[j * k + l] * gamma[l];
            if (!isfinite(creal(acc)) || !isfinite(cimag(acc))) return 1;
            m[j] = acc;
        }
    }
    return 0;
}
#include "_online_body.h"
#undef SCALAR
#undef SIZE
#undef FINITE
#undef NAME
#undef EIGEN

#define SCALAR double complex
#define SIZE(x) (fabs(creal(x)) + fabs(cimag(x)))
#define FINITE(x) (isfinite(creal(x)) && isfinite(cimag(x)))
#define NAME online_complex
#define EIGEN eigen_complex
/* zgeev on M_a^T (column-major, overwritten); 1 if LAPACK fails or a point is not finite. */
static int eigen_complex(int64_t nb, double complex *mat, const void *geev, double *eig,
                         int64_t n_gamma, const int64_t *ex_src, const int64_t *ex_dst,
                         const int64_t *ex_start, const double complex *K, int64_t width,
                         int64_t k, double complex *pts) {
    double complex *w = (double complex *)eig, *vr = w + nb, *work = vr + nb * nb;
    double *rwork = (double *)(work + WORK(nb));
    double complex *gamma = (double complex *)(rwork + 2 * nb);
    int n = (int)nb, lwork = WORK(nb), info = 0, one = 1;
    ((zgeev_t *)geev)("N", "V", &n, mat, &n, w, NULL, &one, vr, &n, work, &lwork, rwork, &info);
    if (info != 0) return 1;
    for (int64_t e = 0; e < nb; e++) {
        point(vr + e * nb, n_gamma, ex_src, ex_dst, ex_start, gamma);
        double complex *m = pts + e * width;
        for (int64_t j = 0; j < width; j++) {
            double complex acc = 0;
            for (int64_t l = 0; l <= n_gamma; l++) acc += K[j * k + l] * gamma[l];
            if (!isfinite(creal(acc)) || !isfinite(cimag(acc))) return 1;
            m[j] = acc;
        }
    }
    return 0;
}
#include "_online_body.h"
#undef SCALAR
#undef SIZE
#undef FINITE
#undef NAME
#undef EIGEN
