/* Exact integer kernels of the batched stable-intersection engine (tropdeg/engine/batched.py).
 *
 * Plain C, loaded with ctypes (tropdeg/engine/native.py): no Python or numpy headers.  Every array is
 * int64; an item's rows are addressed by an explicit item stride and a direction stride (in
 * elements), and the last axis is contiguous.  Products of two int64 are formed in __int128,
 * so nothing here can overflow silently: a result that leaves |x| < 2^62 (the engine's bound
 * for int64 data) is reported (OVERFLOW, a capacity limit of the int64 state).
 *
 * The inward facet normals of a level of faces are a table of the distinct normals (k rows of
 * n entries) and, per face g and facet p, the row index[g*f + p] of its normal
 * (tropdeg/tropical/fan.py, LevelArrays); a row outside the table is INVALID.
 *
 * Return codes: 0 done, 1 an exact tie (the translate is not generic), 2 a division that
 * leaves a remainder (an internal error), 3 a result that does not fit, 4 a facet normal that
 * is not positive on its face, or not in its table (an internal error).
 */
#include <stdint.h>

typedef __int128 i128;

#define OK 0
#define TIE 1
#define REMAINDER 2
#define OVERFLOW 3
#define INVALID 4
#define LIMIT ((int64_t)1 << 62)

/* The version of the calling convention below; tropdeg/engine/native.py refuses any other. */
#define ABI 11
int tropdeg_kernels_abi(void) { return ABI; }

static int fits(i128 x) { return x < (i128)LIMIT && x > -(i128)LIMIT; }

/* The ratio test of one direction: the row j minimising slack[j] / -rate[j] over rate[j] < 0,
 * compared exactly by cross-multiplication.  *out = j, or -1 if no row blocks (a ray). */
static int ratio_one(int64_t rows, const int64_t *slack, const int64_t *rate, int64_t *out) {
    int64_t best = -1, num = 0, den = 1;
    int tie = 0; /* another row attains the current minimum */
    for (int64_t j = 0; j < rows; j++) {
        if (rate[j] >= 0) continue;
        int64_t n = slack[j], d = -rate[j];
        if (best < 0) {
            best = j, num = n, den = d;
            continue;
        }
        i128 lhs = (i128)n * den, rhs = (i128)num * d;
        if (lhs < rhs) {
            best = j, num = n, den = d, tie = 0;
        } else if (lhs == rhs) {
            tie = 1;
        }
    }
    if (tie) return TIE; /* only a tie at the minimum: one above it does not matter */
    *out = best;
    return OK;
}

/* For items i < k and directions p < d: out[i*d + p] = the blocking row of direction p.
 * slack: row i at slack + i*s_item; rates: item i, direction p at rates + i*r_item + p*r_dir. */
int ratio_test(int64_t k, int64_t d, int64_t rows, const int64_t *slack, int64_t s_item,
               const int64_t *rates, int64_t r_item, int64_t r_dir, int64_t *out) {
    for (int64_t i = 0; i < k; i++) {
        for (int64_t p = 0; p < d; p++) {
            int status = ratio_one(rows, slack + i * s_item, rates + i * r_item + p * r_dir,
                                   out + i * d + p);
            if (status) return status;
        }
    }
    return OK;
}

/* The walks into cofaces.  Walk w starts at point pt[w] of V(F) (scale c, state rows at
 * state + pt*s_item: column 0 holds the slacks in its first `rows` entries, column 1 + q the
 * direction releasing tie q) along the ray rays[ray[w]] (n coordinates) of a coface:
 *
 *     delta[x] = c * rho[ext[x]] - sum_q rho[tiecoord[pt, q]] * state[pt, 1 + q, x]
 *
 * for x < width (ext maps entry x to the ambient coordinate it reads); row[w] receives the
 * ratio test of its first `rows` entries (-1: the walk does not stop).  With full == 0 only
 * those entries are computed, in the single scratch row delta_out; with full != 0 all of
 * delta, in delta_out + w*width.  With small != 0 the caller guarantees max|rho| * (max c + m *
 * max|state[:, 1:]|) < 2^62, so that int64 arithmetic is exact; otherwise every entry is
 * accumulated in 128 bits and must fit (|delta| < 2^62), or OVERFLOW is returned.  Each of the
 * m + 1 products is below max|rho| * 2^63, and the caller guarantees max|rho| * (m + 1) < 2^60,
 * so the sum cannot overflow. */
int enter_walks(int64_t nw, int64_t rows, int64_t width, int64_t m, int64_t n,
                const int64_t *pt, const int64_t *ray, const int64_t *scale,
                const int64_t *state, int64_t s_item, int64_t s_dir, const int64_t *rays,
                const int64_t *ext, const int64_t *tiecoord, int64_t full, int64_t small,
                int64_t *delta_out, int64_t *row) {
    int64_t upto = full ? width : rows;
    for (int64_t w = 0; w < nw; w++) {
        int64_t i = pt[w];
        const int64_t *st = state + i * s_item;
        const int64_t *r = rays + ray[w] * n;
        const int64_t *tc = tiecoord + i * m;
        int64_t *delta = delta_out + (full ? w * width : 0);
        int64_t c = scale[i];
        if (small) {
            for (int64_t x = 0; x < upto; x++) delta[x] = c * r[ext[x]];
            for (int64_t q = 0; q < m; q++) {
                int64_t f = r[tc[q]];
                if (!f) continue;
                const int64_t *dq = st + (1 + q) * s_dir;
                for (int64_t x = 0; x < upto; x++) delta[x] -= f * dq[x];
            }
        } else {
            for (int64_t x = 0; x < upto; x++) {
                i128 acc = (i128)c * r[ext[x]];
                for (int64_t q = 0; q < m; q++) {
                    int64_t f = r[tc[q]];
                    if (f) acc -= (i128)f * st[(1 + q) * s_dir + x];
                }
                if (!fits(acc)) return OVERFLOW;
                delta[x] = (int64_t)acc;
            }
        }
        int status = ratio_one(rows, st, delta, row + w);
        if (status) return status;
    }
    return OK;
}

/* The inverse of an odd d modulo 2^64 (Newton's iteration doubles the correct low bits). */
static uint64_t inverse_odd(uint64_t d) {
    uint64_t x = d; /* correct to 3 bits: d * d = 1 mod 8 */
    for (int k = 0; k < 5; k++) x *= 2 - d * x;
    return x;
}

static int64_t max_abs(int64_t bound, int64_t x) { return x > bound ? x : (-x > bound ? -x : bound); }

/* The rank-one update with exact division, for items i < k, columns c < cols, entries w < width:
 *
 *     out[i, c, w] = (a[i] * M[idx[i], c, w] + u[i, c] * v[i, w]) / div[i],
 *
 * M[idx[i], c] at M + idx[i]*m_item + c*m_col, u at u + i*u_item + c, v at v + i*v_item, out at out + i*o_item
 * + c*width.  The division must be exact and the quotient must fit.  bounds[0] and bounds[1]
 * receive max |out| over column 0 and over the other columns.
 *
 * With small != 0 the caller guarantees |a*M| + |u*v| < 2^62: the numerator is formed in int64
 * and divided exactly by a multiplication with the inverse of the odd part of div modulo 2^64,
 * verified by multiplying back (|q| <= 2^62 / div, so q * div cannot overflow).  Otherwise the
 * numerator is formed in 128 bits and divided the same way (a 128-bit division only to tell a
 * remainder from a quotient of 2^62 / div or more).
 *
 * With ties >= 0, column 0 of every out[i] must be the slacks of a new vertex: among its first
 * `rows` entries exactly `ties` zeros and no negative entry; anything else is INVALID (an
 * infeasible vertex, or a second new tight row: an internal error of the engine). */
int rank_one(int64_t k, int64_t cols, int64_t width, const int64_t *idx, const int64_t *a,
             const int64_t *M,
             int64_t m_item, int64_t m_col, const int64_t *u, int64_t u_item, const int64_t *v,
             int64_t v_item, const int64_t *div, int64_t *out, int64_t o_item, int64_t small,
             int64_t *bounds, int64_t rows, int64_t ties) {
    int64_t b0 = 0, b1 = 0;
    for (int64_t i = 0; i < k; i++) {
        int64_t ai = a[i], di = div[i];
        if (di <= 0) return REMAINDER;
        const int64_t *vi = v + i * v_item;
        int shift = __builtin_ctzll((unsigned long long)di);
        int64_t odd = di >> shift;
        uint64_t inv = inverse_odd((uint64_t)odd);
        int64_t low = ((int64_t)1 << shift) - 1, lim = LIMIT / di;
        for (int64_t c = 0; c < cols; c++) {
            const int64_t *mc = M + idx[i] * m_item + c * m_col;
            int64_t uc = u[i * u_item + c];
            int64_t *o = out + i * o_item + c * width;
            int64_t b = 0;
            if (small) {
                for (int64_t w = 0; w < width; w++) {
                    int64_t num = ai * mc[w] + uc * vi[w];
                    if (num & low) return REMAINDER;
                    int64_t half = num >> shift;
                    int64_t q = (int64_t)((uint64_t)half * inv);
                    if (q > lim || q < -lim || q * odd != half) return REMAINDER;
                    o[w] = q;
                    b = max_abs(b, q);
                }
            } else {
                for (int64_t w = 0; w < width; w++) {
                    i128 num = (i128)ai * mc[w] + (i128)uc * vi[w];
                    /* the same exact division in 128 bits: num / 2^shift, then the inverse of
                     * the odd part modulo 2^64 gives the quotient if it fits, verified by
                     * multiplying back; otherwise a (slow) 128-bit division tells a remainder
                     * from a quotient that does not fit */
                    int64_t q = 0;
                    int ok = !(num & low);
                    if (ok) {
                        i128 half = num >> shift;
                        q = (int64_t)((uint64_t)half * inv);
                        ok = fits(q) && (i128)q * odd == half;
                    }
                    if (!ok) {
                        i128 q128 = num / di;
                        if (q128 * di != num) return REMAINDER;
                        return OVERFLOW; /* exact, so the quotient did not fit */
                    }
                    o[w] = q;
                    b = max_abs(b, q);
                }
            }
            if (c == 0) {
                b0 = b > b0 ? b : b0;
                if (ties >= 0) {
                    int64_t zeros = 0;
                    for (int64_t w = 0; w < rows; w++) {
                        if (o[w] < 0) return INVALID;
                        zeros += o[w] == 0;
                    }
                    if (zeros != ties) return INVALID;
                }
            } else {
                b1 = b > b1 ? b : b1;
            }
        }
    }
    bounds[0] = b0;
    bounds[1] = b1;
    return OK;
}

/* The relint tests of candidate vertices.  For items i < k, with w (n entries) a positive
 * multiple of the w-part of the candidate,
 *
 *     w[x] = a[i] * (zs[i, x] + zc[i] * xi[x]) + s[i] * wp[i, x],
 *
 * out[i] = 1 if h . w > 0 for the normal h = table[index[faces[i], p]] of every facet p < f of
 * the face (facets[faces[i], p] >= 0), else 0; a zero on a facet returns TIE (a point on a
 * wall: the translate is not generic).  zs, wp: row i at zs + i*z_item, wp + i*w_item; table
 * (k_table, n), index and facets (faces, f) contiguous.  The caller guarantees
 * n * max|normal| * (max|a| * max|zs + zc*xi| + max|s| * max|wp|) < 2^126, and everything is
 * formed in 128 bits; with small != 0 it guarantees that bound below 2^62, and int64 is
 * exact. */
int relint(int64_t k, int64_t n, int64_t f, const int64_t *faces, const int64_t *table,
           int64_t k_table, const int64_t *index, const int64_t *facets, const int64_t *a,
           const int64_t *zs, int64_t z_item, const int64_t *zc, const int64_t *xi,
           const int64_t *s, const int64_t *wp, int64_t w_item, int64_t small, int64_t *out) {
    i128 w[n > 0 ? n : 1];
    int64_t w64[n > 0 ? n : 1];
    for (int64_t i = 0; i < k; i++) {
        const int64_t *z = zs + i * z_item, *d = wp + i * w_item;
        if (small) {
            for (int64_t x = 0; x < n; x++) w64[x] = a[i] * (z[x] + zc[i] * xi[x]) + s[i] * d[x];
        } else {
            for (int64_t x = 0; x < n; x++)
                w[x] = (i128)a[i] * ((i128)z[x] + (i128)zc[i] * xi[x]) + (i128)s[i] * d[x];
        }
        const int64_t *fa = facets + faces[i] * f, *ix = index + faces[i] * f;
        int64_t inside = 1;
        for (int64_t p = 0; p < f; p++) {
            if (fa[p] < 0) continue;
            if (ix[p] < 0 || ix[p] >= k_table) return INVALID;
            const int64_t *h = table + ix[p] * n;
            int sign;
            if (small) {
                int64_t hw = 0;
                for (int64_t x = 0; x < n; x++) hw += h[x] * w64[x];
                sign = (hw > 0) - (hw < 0);
            } else {
                i128 hw = 0;
                for (int64_t x = 0; x < n; x++)
                    if (h[x]) hw += (i128)h[x] * w[x];
                sign = (hw > 0) - (hw < 0);
            }
            if (sign == 0) return TIE;
            if (sign < 0) inside = 0;
        }
        out[i] = inside;
    }
    return OK;
}

/* The keys of (face, tie set) pairs in one word: for items i < k with t = which[i] (or t = i
 * when which is null), keys[i] = faces[i] * 2^shift + the sum of 2^ties[t, q] over q < m.
 * The caller guarantees faces[i] < 2^(62 - shift) and distinct ties below shift (<= 62); a
 * tie outside 0 .. shift - 1, or a face outside that range, is OVERFLOW. */
int tie_keys(int64_t k, int64_t m, int64_t shift, const int64_t *faces, const int64_t *ties,
             const int64_t *which, int64_t *keys) {
    int64_t top = (int64_t)1 << (62 - shift);
    for (int64_t i = 0; i < k; i++) {
        const int64_t *t = ties + (which ? which[i] : i) * m;
        int64_t mask = 0;
        for (int64_t q = 0; q < m; q++) {
            if (t[q] < 0 || t[q] >= shift) return OVERFLOW;
            mask |= (int64_t)1 << t[q];
        }
        if (faces[i] < 0 || faces[i] >= top) return OVERFLOW;
        keys[i] = (faces[i] << shift) | mask;
    }
    return OK;
}

/* Hash sets of keys of `words` int64 each, the first non-negative (a face index, or the whole
 * key when words == 1): open addressing with linear probing in a table of capacity cap (a
 * power of two, kept at most half full by the caller) of cap * words entries; an empty slot
 * has -1 as its first word.  A key is one word face * 2^R + bitmask(T) when that fits in 62
 * bits, else the face and the bitmask of T in 62-bit words (tropdeg/engine/batched.py). */
static uint64_t mix(uint64_t x) { /* the splitmix64 finaliser */
    x ^= x >> 30;
    x *= 0xbf58476d1ce4e5b9ULL;
    x ^= x >> 27;
    x *= 0x94d049bb133111ebULL;
    x ^= x >> 31;
    return x;
}

static uint64_t slot_of(const int64_t *key, int64_t words, int64_t cap) {
    uint64_t x = 0;
    for (int64_t k = 0; k < words; k++) x = mix(x ^ (uint64_t)key[k]);
    return x & (uint64_t)(cap - 1);
}

static int same_key(const int64_t *a, const int64_t *b, int64_t words) {
    for (int64_t k = 0; k < words; k++)
        if (a[k] != b[k]) return 0;
    return 1;
}

/* The slot of key in the table: where it is, or the empty slot where it belongs. */
static uint64_t find_slot(const int64_t *key, int64_t words, const int64_t *table, int64_t cap) {
    uint64_t s = slot_of(key, words, cap);
    while (table[s * words] != -1 && !same_key(table + s * words, key, words))
        s = (s + 1) & (uint64_t)(cap - 1);
    return s;
}

/* Insert keys[0..n) (row i at keys + i*words) into the set; fresh[h++] = i for every key not in
 * it before (the first occurrence of a new key), *count = h. */
int insert_keys(int64_t n, int64_t words, const int64_t *keys, int64_t *table, int64_t cap,
                int64_t *fresh, int64_t *count) {
    int64_t h = 0;
    for (int64_t i = 0; i < n; i++) {
        const int64_t *key = keys + i * words;
        if (key[0] < 0) return OVERFLOW;
        uint64_t s = find_slot(key, words, table, cap);
        if (table[s * words] == -1) {
            for (int64_t k = 0; k < words; k++) table[s * words + k] = key[k];
            fresh[h++] = i;
        }
    }
    *count = h;
    return OK;
}

/* mult[i] = the number of occurrences of keys[i] among keys[0..n), with an empty table and a
 * zeroed counts array of capacity cap as scratch.  The first pass counts, and leaves in
 * mult[i] the slot of keys[i], which the second pass reads the count of. */
int key_counts(int64_t n, int64_t words, const int64_t *keys, int64_t *table, int64_t *counts,
               int64_t cap, int64_t *mult) {
    for (int64_t i = 0; i < n; i++) {
        const int64_t *key = keys + i * words;
        if (key[0] < 0) return OVERFLOW;
        uint64_t s = find_slot(key, words, table, cap);
        if (table[s * words] == -1)
            for (int64_t k = 0; k < words; k++) table[s * words + k] = key[k];
        counts[s]++;
        mult[i] = (int64_t)s;
    }
    for (int64_t i = 0; i < n; i++) mult[i] = counts[mult[i]];
    return OK;
}

static int64_t gcd64(int64_t a, int64_t b) { /* of non-negative a, b; gcd(0, b) = b */
    while (b) {
        int64_t t = a % b;
        a = b, b = t;
    }
    return a;
}

/* The entering data of a level of faces (tropdeg/engine/batched.py, _level): the pairs (g, p)
 * of a face g < faces and a facet p < f of it (facets[g*f + p] >= 0, a face one level down,
 * below n_below), listed by that facet.  For each pair, with h(x) = normal . prim[x] over the
 * rays x = rays[g*r + k] >= 0 of g (prim: n entries per ray; the normal is row
 * index[g*f + p] of table, k_table rows of n entries):
 *
 *     ray_out[q] = the first ray of g with the smallest h > 0,
 *     ratio_out[q] = that h / gcd of h over the rays of g,
 *     face_out[q] = g,
 *
 * where the pairs on facet F are q = start[F] .. start[F + 1] - 1, in the order of (g, p)
 * (a counting sort; start has n_below + 1 entries, the outputs one per pair).  With
 * small != 0 the caller guarantees n * max|table| * max|prim| < 2^62, and h is formed in
 * int64; otherwise in 128 bits, and it must fit (|h| < 2^62, else OVERFLOW).  An h < 0, no
 * h > 0, a row outside the table or a facet outside 0 .. n_below - 1 is INVALID. */
int level_cofaces(int64_t faces, int64_t f, int64_t r, int64_t n, const int64_t *rays,
                  const int64_t *facets, const int64_t *table, int64_t k_table,
                  const int64_t *index, const int64_t *prim, int64_t small, int64_t n_below,
                  int64_t *start, int64_t *face_out, int64_t *ray_out, int64_t *ratio_out) {
    for (int64_t b = 0; b <= n_below; b++) start[b] = 0;
    for (int64_t q = 0; q < faces * f; q++) {
        int64_t below = facets[q];
        if (below < 0) continue;
        if (below >= n_below) return INVALID;
        start[below + 1]++;
    }
    for (int64_t b = 0; b < n_below; b++) start[b + 1] += start[b];
    for (int64_t g = 0; g < faces; g++) {
        const int64_t *gr = rays + g * r;
        for (int64_t p = 0; p < f; p++) {
            int64_t below = facets[g * f + p];
            if (below < 0) continue;
            int64_t row = index[g * f + p];
            if (row < 0 || row >= k_table) return INVALID;
            const int64_t *h = table + row * n;
            int64_t low = 0, arg = -1, content = 0;
            for (int64_t k = 0; k < r; k++) {
                if (gr[k] < 0) continue;
                const int64_t *x = prim + gr[k] * n;
                int64_t v = 0;
                if (small) {
                    for (int64_t c = 0; c < n; c++) v += h[c] * x[c];
                } else {
                    i128 acc = 0;
                    for (int64_t c = 0; c < n; c++) acc += (i128)h[c] * x[c];
                    if (!fits(acc)) return OVERFLOW;
                    v = (int64_t)acc;
                }
                if (v < 0) return INVALID;
                if (v > 0 && (arg < 0 || v < low)) low = v, arg = gr[k];
                content = gcd64(content, v);
            }
            if (arg < 0) return INVALID;
            int64_t q = start[below]++; /* the next slot of this facet */
            face_out[q] = g;
            ray_out[q] = arg;
            ratio_out[q] = low / content;
        }
    }
    /* the slots were advanced to the start of the next facet: shift back */
    for (int64_t b = n_below; b > 0; b--) start[b] = start[b - 1];
    start[0] = 0;
    return OK;
}
