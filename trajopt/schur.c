/* A symmetric indefinite LDL^T behind MA27's interface, for the KKT systems of an interior
   point method whose constraint rows are dense in few variables.

   IPOPT's augmented system for n variables and m inequality rows has n + 2m rows: each row's
   slack and multiplier form a 2 x 2 block that touches only its row's variables. A general
   sparse solver orders and amalgamates these into large dense fronts; here the analysis
   splits the nodes into "heavy" ones (the variables, found as the nodes of highest degree)
   and small independent blocks of "light" ones, eliminates every light block exactly (Bunch-
   Kaufman pivoting within the block) and factorises the dense Schur complement of the heavy
   nodes (Bunch-Kaufman, full storage). The inertia is the sum of the blocks' and the Schur
   complement's (Haynsworth). Pivoting stays within a block: a block that is singular on its
   own (a pivot at most TINY of the terms it was summed from) is reported as a singular matrix
   (IFLAG -5), which IPOPT answers with a perturbation.

   MA27's conventions are kept where IPOPT reads them: 1-based triplets of one triangle
   (duplicates summed, entries out of range ignored with IFLAG 1 in the analysis), the
   values in A(1:NZ) on entry to the factorisation and kept there, INFO(1) the flag, INFO(2)
   the size asked for (IFLAG -3, -4) or the rank (IFLAG 3), INFO(5) and INFO(6) the real and
   integer space the factorisation needs, INFO(15) the number of negative eigenvalues (the
   solve writes no INFO: IPOPT before 3.14.14 passed it 5 doubles). The
   analysis keeps the split in IKEEP and NSTEPS; the factorisation rebuilds the rest in IW from
   them and the triplets (IPOPT gives IW anew after the analysis), or reuses the IW of the last
   one when hashes of the structure and of that layout match. ICNTL and CNTL are
   accepted and not read (IPOPT's pivot tolerance changes nothing here). A structure that does
   not split into at most HEAVY_MAX heavy nodes fails the analysis (IFLAG -1). No state
   outside the arguments: any number of factorisations may run at once on their own arrays.
   Loops in a fixed order, built without contraction or reassociation: the same bits on every
   x86-64. */
#include "schur.h"

#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define BLOCK_MAX 32    /* nodes in a light block */
#define HEAVY_MAX 2048  /* nodes in the dense Schur complement */
#define ROUNDS 64       /* rounds of the split */
#define ALPHA 0.6403882032022076 /* Bunch-Kaufman's (1 + sqrt(17)) / 8 */
#define TINY 0x1p-40 /* a pivot this small against the terms it was summed from is zero */

/* IW's header: then heavy (h), bstart (nb + 1), light (n - h), hstart (nb + 1), aoff (nb + 1),
   pivl (n - h), perml (n - h), pivh (h), permh (h), dest (nz), hlist (sum of h_b) */
enum { MAGIC, N_AT, NZ_AT, NB_AT, H_AT, MAXK_AT, SUMHB_AT, S_AT, MAXKH_AT, LA_AT, HASH_AT,
       BODY_AT = HASH_AT + 2, HEADER = BODY_AT + 2 };
#define SIZE_MAX_INT (INT_MAX / 8) /* IPOPT allocates several times what INFO(5), INFO(6) ask */
#define MAGIC_VALUE 0x5c4a27

typedef struct {
    int n, nz, nb, h, maxk, sumhb;
    int *heavy, *bstart, *light, *hstart, *aoff, *pivl, *perml, *pivh, *permh, *dest, *hlist;
    long s_at, la, liw, maxkh;
} Layout;

static void point(Layout *L, int *iw) {
    int *p = iw + HEADER;
    L->heavy = p; p += L->h;
    L->bstart = p; p += L->nb + 1;
    L->light = p; p += L->n - L->h;
    L->hstart = p; p += L->nb + 1;
    L->aoff = p; p += L->nb + 1;
    L->pivl = p; p += L->n - L->h;
    L->perml = p; p += L->n - L->h;
    L->pivh = p; p += L->h;
    L->permh = p; p += L->h;
    L->dest = p; p += L->nz;
    L->hlist = p;
}

static long iw_size(int n, int nz, int nb, int h, int sumhb) {
    return (long)HEADER + 2L * h + 3L * (nb + 1) + 3L * (n - h) + 2L * h + nz + sumhb;
}

/* Bunch-Kaufman LDL^T of the symmetric n x n matrix m (full row-major storage, both
   triangles): L unit lower in the strict lower triangle, D's 1 x 1 and 2 x 2 blocks on and
   below the diagonal, piv 1 (a 1 x 1 pivot), 2 and 0 (the two rows of a 2 x 2 one), perm the
   original index of each position. Counts the negative eigenvalues and the zero pivots: a
   pivot is zero when it is at most TINY times the magnitude of the terms it was summed from
   (mag: on entry, that of each diagonal entry; rounding leaves about 1e-16 of it where the
   exact pivot is zero, and IPOPT's perturbations are far above TINY). */
static void bk_factor(int n, double *m, int *perm, int *piv, double *mag, int *neg,
                      int *zero) {
    for (int i = 0; i < n; i++) perm[i] = i;
    int k = 0;
    while (k < n) {
        double akk = fabs(m[(long)k * n + k]), colmax = 0.0;
        int r = k;
        for (int i = k + 1; i < n; i++) {
            double v = fabs(m[(long)i * n + k]);
            if (v > colmax) { colmax = v; r = i; }
        }
        if (akk == 0.0 && colmax == 0.0) { /* a zero column: singular */
            piv[k] = 1;
            (*zero)++;
            k++;
            continue;
        }
        int kp = k, size = 1;
        if (akk < ALPHA * colmax) {
            double rowmax = 0.0;
            for (int j = k; j < n; j++) {
                if (j == r) continue;
                double v = fabs(m[(long)r * n + j]);
                if (v > rowmax) rowmax = v;
            }
            if (akk * rowmax >= ALPHA * colmax * colmax) {
                kp = k;
            } else if (fabs(m[(long)r * n + r]) >= ALPHA * rowmax) {
                kp = r;
            } else {
                kp = r;
                size = 2;
            }
        }
        int kk = k + size - 1;
        if (kp != kk) { /* rows, then columns, kk and kp swapped */
            for (int j = 0; j < n; j++) {
                double t = m[(long)kk * n + j];
                m[(long)kk * n + j] = m[(long)kp * n + j];
                m[(long)kp * n + j] = t;
            }
            for (int i = 0; i < n; i++) {
                double t = m[(long)i * n + kk];
                m[(long)i * n + kk] = m[(long)i * n + kp];
                m[(long)i * n + kp] = t;
            }
            int t = perm[kk];
            perm[kk] = perm[kp];
            perm[kp] = t;
            double u = mag[kk];
            mag[kk] = mag[kp];
            mag[kp] = u;
        }
        if (size == 1) {
            double d = m[(long)k * n + k];
            piv[k] = 1;
            if (fabs(d) <= TINY * mag[k]) (*zero)++;
            else if (d < 0.0) (*neg)++;
            for (int i = k + 1; i < n; i++) {
                double li = m[(long)i * n + k] / d;
                for (int j = k + 1; j <= i; j++) {
                    double v = m[(long)i * n + j] - li * m[(long)j * n + k];
                    m[(long)i * n + j] = v;
                }
                mag[i] += fabs(li * m[(long)i * n + k]);
            }
            for (int i = k + 1; i < n; i++) {
                m[(long)i * n + k] /= d;
                for (int j = k + 1; j < i; j++) m[(long)j * n + i] = m[(long)i * n + j];
            }
            k++;
        } else {
            double a = m[(long)k * n + k], b = m[(long)(k + 1) * n + k];
            double c = m[(long)(k + 1) * n + k + 1], det = a * c - b * b;
            piv[k] = 2;
            piv[k + 1] = 0;
            if (fabs(det) <= TINY * (fabs(a * c) + b * b)) *zero += 2;
            else if (det < 0.0) (*neg)++;
            else if (a + c < 0.0) *neg += 2;
            for (int i = k + 2; i < n; i++) {
                double ui = m[(long)i * n + k], vi = m[(long)i * n + k + 1];
                double l1 = (c * ui - b * vi) / det, l2 = (a * vi - b * ui) / det;
                for (int j = k + 2; j <= i; j++) {
                    double v = m[(long)i * n + j] - (l1 * m[(long)j * n + k]
                                                     + l2 * m[(long)j * n + k + 1]);
                    m[(long)i * n + j] = v;
                }
                mag[i] += fabs(l1 * ui) + fabs(l2 * vi);
            }
            for (int i = k + 2; i < n; i++) {
                double ui = m[(long)i * n + k], vi = m[(long)i * n + k + 1];
                m[(long)i * n + k] = (c * ui - b * vi) / det;
                m[(long)i * n + k + 1] = (a * vi - b * ui) / det;
                for (int j = k + 2; j < i; j++) m[(long)j * n + i] = m[(long)i * n + j];
            }
            k += 2;
        }
    }
}

/* x := m^{-1} x from bk_factor's factors, with c as n doubles of scratch. */
static void bk_solve(int n, const double *m, const int *perm, const int *piv, double *x,
                     double *c) {
    for (int k = 0; k < n; k++) c[k] = x[perm[k]];
    for (int k = 0; k < n; k++) {
        if (piv[k] == 1) {
            for (int i = k + 1; i < n; i++) c[i] -= m[(long)i * n + k] * c[k];
        } else if (piv[k] == 2) {
            for (int i = k + 2; i < n; i++)
                c[i] -= m[(long)i * n + k] * c[k] + m[(long)i * n + k + 1] * c[k + 1];
        }
    }
    for (int k = 0; k < n; k++) {
        if (piv[k] == 1) { /* a zero pivot's component 0, as MA27 leaves it */
            double d = m[(long)k * n + k];
            c[k] = d != 0.0 ? c[k] / d : 0.0;
        } else if (piv[k] == 2) {
            double a = m[(long)k * n + k], b = m[(long)(k + 1) * n + k];
            double d = m[(long)(k + 1) * n + k + 1], det = a * d - b * b;
            double u = c[k], v = c[k + 1];
            c[k] = (d * u - b * v) / det;
            c[k + 1] = (a * v - b * u) / det;
        }
    }
    for (int k = n - 1; k >= 0; k--) {
        if (piv[k] == 1) {
            for (int i = k + 1; i < n; i++) c[k] -= m[(long)i * n + k] * c[i];
        } else if (piv[k] == 0) { /* the second row of a 2 x 2 pivot at k - 1 */
            for (int i = k + 1; i < n; i++) {
                c[k - 1] -= m[(long)i * n + k - 1] * c[i];
                c[k] -= m[(long)i * n + k] * c[i];
            }
        }
    }
    for (int k = 0; k < n; k++) x[perm[k]] = c[k];
}

/* x := m^{-1} x for the k x ncol row-major x, from bk_factor's factors (as bk_solve does
   column by column), with t as k x ncol doubles of scratch. */
static void bk_solve_rows(int k, const double *m, const int *perm, const int *piv, double *x,
                          int ncol, double *t) {
    for (int r = 0; r < k; r++) memcpy(t + (long)r * ncol, x + (long)perm[r] * ncol,
                                       sizeof(double) * (size_t)ncol);
    for (int r = 0; r < k; r++) {
        const double *tr = t + (long)r * ncol;
        if (piv[r] == 1) {
            for (int i = r + 1; i < k; i++) {
                double l = m[(long)i * k + r], *ti = t + (long)i * ncol;
                for (int q = 0; q < ncol; q++) ti[q] -= l * tr[q];
            }
        } else if (piv[r] == 2) {
            const double *tn = tr + ncol;
            for (int i = r + 2; i < k; i++) {
                double l1 = m[(long)i * k + r], l2 = m[(long)i * k + r + 1];
                double *ti = t + (long)i * ncol;
                for (int q = 0; q < ncol; q++) ti[q] -= l1 * tr[q] + l2 * tn[q];
            }
        }
    }
    for (int r = 0; r < k; r++) {
        double *tr = t + (long)r * ncol;
        if (piv[r] == 1) {
            double d = m[(long)r * k + r];
            for (int q = 0; q < ncol; q++) tr[q] = d != 0.0 ? tr[q] / d : 0.0;
        } else if (piv[r] == 2) {
            double a = m[(long)r * k + r], b = m[(long)(r + 1) * k + r];
            double d = m[(long)(r + 1) * k + r + 1], det = a * d - b * b, *tn = tr + ncol;
            for (int q = 0; q < ncol; q++) {
                double u = tr[q], v = tn[q];
                tr[q] = (d * u - b * v) / det;
                tn[q] = (a * v - b * u) / det;
            }
        }
    }
    for (int r = k - 1; r >= 0; r--) {
        double *tr = t + (long)r * ncol;
        if (piv[r] == 1) {
            for (int i = r + 1; i < k; i++) {
                double l = m[(long)i * k + r];
                const double *ti = t + (long)i * ncol;
                for (int q = 0; q < ncol; q++) tr[q] -= l * ti[q];
            }
        } else if (piv[r] == 0) {
            double *tp = tr - ncol;
            for (int i = r + 1; i < k; i++) {
                double l1 = m[(long)i * k + r - 1], l2 = m[(long)i * k + r];
                const double *ti = t + (long)i * ncol;
                for (int q = 0; q < ncol; q++) {
                    tp[q] -= l1 * ti[q];
                    tr[q] -= l2 * ti[q];
                }
            }
        }
    }
    for (int r = 0; r < k; r++) memcpy(x + (long)perm[r] * ncol, t + (long)r * ncol,
                                       sizeof(double) * (size_t)ncol);
}

static int valid(int n, int i, int j) { return i >= 1 && i <= n && j >= 1 && j <= n; }

/* The split into heavy nodes and light blocks, into ikeep (ikeep[i] = -(heavy index + 1), or
   the block; ikeep[n + i] its position in the block); the number of blocks, or -1 when the
   structure does not split into at most HEAVY_MAX heavy nodes. Round after round the nodes of
   highest degree in each connected light component larger than BLOCK_MAX become heavy (in a
   KKT system: the variables first), and after ROUNDS rounds every node of such a one. */
static int split(int n, int nz, const int *irn, const int *icn, int *ikeep) {
    int *start = calloc((size_t)n + 1, sizeof(int)), *adj = malloc(sizeof(int) * (2L * nz + 1));
    int *heavy = calloc((size_t)n, sizeof(int)), *comp = malloc(sizeof(int) * ((size_t)n + 1));
    int *queue = malloc(sizeof(int) * ((size_t)n + 1)), *deg = malloc(sizeof(int) * ((size_t)n + 1));
    int *size = malloc(sizeof(int) * ((size_t)n + 1)), *most = malloc(sizeof(int) * ((size_t)n + 1));
    int *fill = malloc(sizeof(int) * ((size_t)n + 1));
    int nb = -1;
    if (!start || !adj || !heavy || !comp || !queue || !deg || !size || !most || !fill) goto done;
    for (int t = 0; t < nz; t++)
        if (valid(n, irn[t], icn[t]) && irn[t] != icn[t]) {
            start[irn[t]]++;
            start[icn[t]]++;
        }
    for (int i = 0; i < n; i++) start[i + 1] += start[i];
    memcpy(fill, start, sizeof(int) * (size_t)n);
    for (int t = 0; t < nz; t++)
        if (valid(n, irn[t], icn[t]) && irn[t] != icn[t]) {
            int i = irn[t] - 1, j = icn[t] - 1;
            adj[fill[i]++] = j;
            adj[fill[j]++] = i;
        }
    int heavies = 0;
    for (int round = 0; round <= ROUNDS; round++) {
        for (int i = 0; i < n; i++) {
            deg[i] = 0;
            if (!heavy[i])
                for (int e = start[i]; e < start[i + 1]; e++) deg[i] += !heavy[adj[e]];
            comp[i] = -1;
        }
        int ncomp = 0, oversized = 0;
        for (int s = 0; s < n; s++) {
            if (heavy[s] || comp[s] >= 0) continue;
            int head = 0, tail = 0;
            queue[tail++] = s;
            comp[s] = ncomp;
            size[ncomp] = 0;
            most[ncomp] = 0;
            while (head < tail) {
                int i = queue[head++];
                size[ncomp]++;
                if (deg[i] > most[ncomp]) most[ncomp] = deg[i];
                for (int e = start[i]; e < start[i + 1]; e++) {
                    int j = adj[e];
                    if (!heavy[j] && comp[j] < 0) {
                        comp[j] = ncomp;
                        queue[tail++] = j;
                    }
                }
            }
            oversized += size[ncomp] > BLOCK_MAX;
            ncomp++;
        }
        if (!oversized) {
            int h = 0;
            for (int b = 0; b < ncomp; b++) size[b] = 0;
            for (int i = 0; i < n; i++) {
                if (heavy[i]) {
                    ikeep[i] = -(++h);
                    ikeep[n + i] = 0;
                } else {
                    ikeep[i] = comp[i];
                    ikeep[n + i] = size[comp[i]]++;
                }
                ikeep[2 * n + i] = 0;
            }
            nb = ncomp;
            goto done;
        }
        /* in each oversized block, the nodes of at least half its largest degree; in the
           last round, every node of it */
        for (int i = 0; i < n; i++)
            if (!heavy[i] && size[comp[i]] > BLOCK_MAX
                    && (2 * deg[i] >= most[comp[i]] || round == ROUNDS - 1)) {
                heavy[i] = 1;
                heavies++;
            }
        if (heavies > HEAVY_MAX) break;
    }
done:
    free(start); free(adj); free(heavy); free(comp); free(queue); free(deg); free(size);
    free(most); free(fill);
    return nb;
}

/* The layout of IW and A for the split in ikeep: into a new array of IW's length (the caller
   frees it), and L's sizes; NULL when memory runs out or ikeep is not a split. */
static int *layout(int n, int nz, const int *irn, const int *icn, const int *ikeep, int nb,
                   Layout *L) {
    int h = 0, maxk = 0;
    if (nb < 0) return NULL;
    int *k = calloc((size_t)nb + 1, sizeof(int)), *count = calloc((size_t)nb + 1, sizeof(int));
    for (int i = 0; i < n; i++) {
        if (ikeep[i] < 0) h++;
        else if (ikeep[i] < nb && k) k[ikeep[i]]++;
        else { free(k); free(count); return NULL; }
    }
    /* ikeep must be a split: heavy indices 0..h-1 and each block's positions 0..k_b-1, once */
    int *seen = calloc((size_t)n + 1, sizeof(int)), bad = !seen || h > HEAVY_MAX;
    for (int b = 0; b < nb && !bad; b++) bad = k[b] > BLOCK_MAX || k[b] < 1;
    for (int i = 0, at = 0; i < nb && !bad; i++) { count[i] = at; at += k[i]; }
    for (int i = 0; i < n && !bad; i++) {
        long slot = ikeep[i] < 0 ? -(long)ikeep[i] - 1
                                  : (long)h + count[ikeep[i]] + ikeep[n + i];
        bad = (ikeep[i] < 0 ? slot >= h : ikeep[n + i] < 0 || ikeep[n + i] >= k[ikeep[i]])
              || seen[slot]++;
    }
    free(seen);
    if (bad) { free(k); free(count); return NULL; }
    memset(count, 0, sizeof(int) * ((size_t)nb + 1));
    int *byblock = malloc(sizeof(int) * ((size_t)nz + 1)), *stamp = malloc(sizeof(int) * ((size_t)h + 1));
    int *where = malloc(sizeof(int) * ((size_t)h + 1)), *cols = malloc(sizeof(int) * ((size_t)nz + 1));
    int *hb = calloc((size_t)nb + 1, sizeof(int)), *qs = malloc(sizeof(int) * ((size_t)h + 1));
    int *iw = NULL;
    if (!k || !count || !byblock || !stamp || !where || !cols || !hb || !qs) goto fail;
    for (int b = 0; b < nb; b++) if (k[b] > maxk) maxk = k[b];
    /* the light-heavy entries grouped by block, each block's heavy neighbours in their order */
    for (int t = 0; t < nz; t++) {
        if (!valid(n, irn[t], icn[t])) continue;
        int ci = ikeep[irn[t] - 1], cj = ikeep[icn[t] - 1];
        if ((ci < 0) != (cj < 0)) count[ci < 0 ? cj : ci]++;
    }
    int total = 0;
    for (int b = 0; b < nb; b++) { int c = count[b]; count[b] = total; total += c; }
    count[nb] = total;
    int *next = malloc(sizeof(int) * ((size_t)nb + 1));
    if (!next) goto fail;
    memcpy(next, count, sizeof(int) * ((size_t)nb + 1));
    for (int t = 0; t < nz; t++) {
        if (!valid(n, irn[t], icn[t])) continue;
        int ci = ikeep[irn[t] - 1], cj = ikeep[icn[t] - 1];
        if ((ci < 0) != (cj < 0)) byblock[next[ci < 0 ? cj : ci]++] = t;
    }
    free(next);
    for (int q = 0; q < h; q++) stamp[q] = -1;
    int sumhb = 0;
    for (int b = 0; b < nb; b++) { /* each block's heavy neighbours in ascending order */
        int nq = 0;
        for (int e = count[b]; e < count[b + 1]; e++) {
            int t = byblock[e], ci = ikeep[irn[t] - 1], cj = ikeep[icn[t] - 1];
            int q = -(ci < 0 ? ci : cj) - 1;
            if (stamp[q] != b) { stamp[q] = b; qs[nq++] = q; }
        }
        for (int i = 1; i < nq; i++)
            for (int j = i; j > 0 && qs[j - 1] > qs[j]; j--) {
                int t = qs[j]; qs[j] = qs[j - 1]; qs[j - 1] = t;
            }
        for (int i = 0; i < nq; i++) where[qs[i]] = i;
        for (int e = count[b]; e < count[b + 1]; e++) {
            int t = byblock[e], ci = ikeep[irn[t] - 1], cj = ikeep[icn[t] - 1];
            cols[t] = where[-(ci < 0 ? ci : cj) - 1];
        }
        hb[b] = nq;
        sumhb += nq;
    }
    L->n = n; L->nz = nz; L->nb = nb; L->h = h; L->maxk = maxk; L->sumhb = sumhb;
    L->liw = iw_size(n, nz, nb, h, sumhb);
    if (L->liw > SIZE_MAX_INT) goto fail;
    iw = calloc((size_t)L->liw, sizeof(int));
    if (!iw) goto fail;
    iw[MAGIC] = MAGIC_VALUE; iw[N_AT] = n; iw[NZ_AT] = nz; iw[NB_AT] = nb; iw[H_AT] = h;
    iw[MAXK_AT] = maxk; iw[SUMHB_AT] = sumhb;
    point(L, iw);
    long at = nz, maxkh = 0;
    L->bstart[0] = 0; L->hstart[0] = 0;
    for (int b = 0; b < nb; b++) {
        L->bstart[b + 1] = L->bstart[b] + k[b];
        L->hstart[b + 1] = L->hstart[b] + hb[b];
        L->aoff[b] = (int)at;
        at += (long)k[b] * k[b] + (long)k[b] * hb[b];
        if ((long)k[b] * hb[b] > maxkh) maxkh = (long)k[b] * hb[b];
    }
    L->aoff[nb] = (int)at;
    L->s_at = at;
    iw[S_AT] = (int)at;
    L->la = at + (long)h * h + h + 2 * maxkh; /* S, its diagonal's magnitudes, scratch */
    if (L->la > SIZE_MAX_INT) goto fail; /* every offset below fits an int */
    L->maxkh = maxkh;
    iw[MAXKH_AT] = (int)maxkh;
    iw[LA_AT] = (int)L->la;
    for (int i = 0; i < n; i++) {
        if (ikeep[i] < 0) L->heavy[-ikeep[i] - 1] = i;
        else L->light[L->bstart[ikeep[i]] + ikeep[n + i]] = i;
    }
    for (int q = 0; q < h; q++) stamp[q] = -1;
    for (int b = 0; b < nb; b++)
        for (int e = count[b]; e < count[b + 1]; e++) {
            int t = byblock[e], ci = ikeep[irn[t] - 1], cj = ikeep[icn[t] - 1];
            int q = -(ci < 0 ? ci : cj) - 1;
            if (stamp[q] != b) { stamp[q] = b; L->hlist[L->hstart[b] + cols[t]] = q; }
        }
    for (int t = 0; t < nz; t++) {
        if (!valid(n, irn[t], icn[t])) { L->dest[t] = -1; continue; }
        int i = irn[t] - 1, j = icn[t] - 1, ci = ikeep[i], cj = ikeep[j];
        if (ci < 0 && cj < 0) {
            int a = -ci - 1, c = -cj - 1;
            L->dest[t] = (int)(L->s_at + (a > c ? (long)a * h + c : (long)c * h + a));
        } else if (ci >= 0 && cj >= 0) {
            if (ci != cj) goto fail; /* two blocks joined: not a split of this structure */
            int kb = k[ci], a = ikeep[n + i], c = ikeep[n + j];
            L->dest[t] = L->aoff[ci] + (a > c ? a * kb + c : c * kb + a);
        } else {
            int b = ci >= 0 ? ci : cj, p = ikeep[n + (ci >= 0 ? i : j)];
            L->dest[t] = L->aoff[b] + k[b] * k[b] + p * hb[b] + cols[t];
        }
    }
    free(k); free(count); free(byblock); free(stamp); free(where); free(cols); free(hb);
    free(qs);
    return iw;
fail:
    free(k); free(count); free(byblock); free(stamp); free(where); free(cols); free(hb);
    free(qs); free(iw);
    return NULL;
}

/* A 64-bit FNV-1a hash of the structure: a factorisation whose IW holds the layout of the
   same structure (IPOPT's next factorisation) reuses it. */
static unsigned long long structure_hash(int n, int nz, const int *irn, const int *icn,
                                         const int *ikeep, int nsteps) {
    unsigned long long hsh = 1469598103934665603ULL;
#define MIX(v) (hsh = (hsh ^ (unsigned)(v)) * 1099511628211ULL)
    MIX(n); MIX(nz); MIX(nsteps);
    for (int t = 0; t < nz; t++) { MIX(irn[t]); MIX(icn[t]); }
    for (int i = 0; i < 2 * n; i++) MIX(ikeep[i]);
#undef MIX
    return hsh;
}

/* The hash of IW's layout (all but the pivots, which each factorisation writes). */
static unsigned long long body_hash(const Layout *L) {
    unsigned long long hsh = 1469598103934665603ULL;
    const int *from[2] = {L->heavy, L->dest}, *to[2] = {L->pivl, L->hlist + L->sumhb};
    for (int part = 0; part < 2; part++)
        for (const int *p = from[part]; p < to[part]; p++)
            hsh = (hsh ^ (unsigned)*p) * 1099511628211ULL;
    return hsh;
}

/* L from IW's header, pointing into iw. */
static void read_header(Layout *L, int *iw) {
    L->n = iw[N_AT]; L->nz = iw[NZ_AT]; L->nb = iw[NB_AT]; L->h = iw[H_AT];
    L->maxk = iw[MAXK_AT]; L->sumhb = iw[SUMHB_AT]; L->s_at = iw[S_AT];
    L->maxkh = iw[MAXKH_AT]; L->la = iw[LA_AT];
    L->liw = iw_size(L->n, L->nz, L->nb, L->h, L->sumhb);
    point(L, iw);
}

void ma27id_(int *icntl, double *cntl) {
    memset(icntl, 0, 30 * sizeof(int));
    memset(cntl, 0, 5 * sizeof(double));
    cntl[0] = 0.1;
}

void ma27ad_(const int *n, const int *nz, const int *irn, const int *icn, int *iw,
             const int *liw, int *ikeep, int *iw1, int *nsteps, const int *iflag,
             const int *icntl, const double *cntl, int *info, double *ops) {
    (void)iw; (void)liw; (void)iw1; (void)iflag; (void)icntl; (void)cntl;
    memset(info, 0, 20 * sizeof(int));
    *ops = 0.0;
    if (*n < 1) { info[0] = -1; info[1] = *n; return; }
    if (*nz < 0) { info[0] = -2; info[1] = *nz; return; }
    int nb = split(*n, *nz, irn, icn, ikeep);
    if (nb < 0) { info[0] = -1; info[1] = *n; return; } /* the structure does not split */
    Layout L;
    int *made = layout(*n, *nz, irn, icn, ikeep, nb, &L);
    if (!made) { info[0] = -1; info[1] = *n; return; }
    free(made);
    for (int t = 0; t < *nz; t++)
        if (!valid(*n, irn[t], icn[t])) info[0] = 1, info[1]++;
    *nsteps = nb;
    info[4] = (int)L.la;
    info[5] = (int)L.liw;
    *ops = (double)L.h * L.h * L.h / 3.0 + 2.0 * (double)L.sumhb * L.h;
}

void ma27bd_(const int *n, const int *nz, const int *irn, const int *icn, double *a,
             const int *la, int *iw, const int *liw, const int *ikeep, const int *nsteps,
             int *maxfrt, int *iw1, const int *icntl, const double *cntl, int *info) {
    (void)iw1; (void)icntl; (void)cntl;
    memset(info, 0, 20 * sizeof(int));
    Layout L;
    unsigned long long hsh = structure_hash(*n, *nz, irn, icn, ikeep, *nsteps);
    int lo = (int)(unsigned)(hsh & 0xffffffffULL), hi = (int)(unsigned)(hsh >> 32);
    int reuse = *liw >= HEADER && iw[MAGIC] == MAGIC_VALUE && iw[HASH_AT] == lo
        && iw[HASH_AT + 1] == hi && iw[N_AT] == *n && iw[NZ_AT] == *nz
        && iw[NB_AT] == *nsteps && iw[H_AT] >= 0 && iw[H_AT] <= *n && iw[SUMHB_AT] >= 0
        && iw_size(iw[N_AT], iw[NZ_AT], iw[NB_AT], iw[H_AT], iw[SUMHB_AT]) <= *liw
        && iw[LA_AT] <= *la;
    if (reuse) {
        read_header(&L, iw);
        unsigned long long body = body_hash(&L);
        reuse = iw[BODY_AT] == (int)(unsigned)(body & 0xffffffffULL)
            && iw[BODY_AT + 1] == (int)(unsigned)(body >> 32);
    }
    if (!reuse) {
        int *made = layout(*n, *nz, irn, icn, ikeep, *nsteps, &L);
        if (!made) { info[0] = -1; info[1] = *n; return; }
        if (L.liw > *liw) { info[0] = -3; info[1] = (int)L.liw; free(made); return; }
        if (L.la > *la) { info[0] = -4; info[1] = (int)L.la; free(made); return; }
        unsigned long long body = body_hash(&L);
        made[HASH_AT] = lo;
        made[HASH_AT + 1] = hi;
        made[BODY_AT] = (int)(unsigned)(body & 0xffffffffULL);
        made[BODY_AT + 1] = (int)(unsigned)(body >> 32);
        memcpy(iw, made, sizeof(int) * (size_t)L.liw);
        free(made);
        point(&L, iw);
    }
    int h = L.h, neg = 0, zero = 0;
    *maxfrt = 2 * h + L.maxk > 0 ? 2 * h + L.maxk : 1; /* ma27cd's scratch */
    memset(a + *nz, 0, sizeof(double) * (size_t)(L.la - *nz));
    for (int t = 0; t < *nz; t++)
        if (L.dest[t] >= 0) a[L.dest[t]] += a[t];
    double *s = a + L.s_at, *mags = s + (long)h * h, *w = mags + h;
    for (int i = 0; i < h; i++) mags[i] = fabs(s[(long)i * h + i]);
    for (int b = 0; b < L.nb; b++) {
        int k = L.bstart[b + 1] - L.bstart[b], hb = L.hstart[b + 1] - L.hstart[b];
        double *m = a + L.aoff[b], *bb = m + (long)k * k;
        int *perm = L.perml + L.bstart[b], *piv = L.pivl + L.bstart[b];
        for (int i = 0; i < k; i++)
            for (int j = 0; j < i; j++) m[j * k + i] = m[i * k + j];
        int zeros = 0;
        double mag[BLOCK_MAX];
        for (int i = 0; i < k; i++) mag[i] = fabs(m[i * k + i]);
        bk_factor(k, m, perm, piv, mag, &neg, &zeros);
        if (zeros) { info[0] = -5; info[1] = L.light[L.bstart[b]] + 1; return; }
        /* w = A_bb^{-1} B_b; then S -= B_b^T w on and below the diagonal (the heavy
           neighbours ascending) */
        memcpy(w, bb, sizeof(double) * (size_t)k * (size_t)hb);
        bk_solve_rows(k, m, perm, piv, w, hb, w + L.maxkh);
        const int *hl = L.hlist + L.hstart[b];
        for (int p = 0; p < k; p++) {
            const double *bp = bb + (long)p * hb, *wp = w + (long)p * hb;
            for (int q1 = 0; q1 < hb; q1++) {
                double coef = bp[q1];
                if (coef == 0.0) continue;
                double *row = s + (long)hl[q1] * h;
                if (hb == h) /* every heavy node: hl[q] = q */
                    for (int q2 = 0; q2 <= q1; q2++) row[q2] -= coef * wp[q2];
                else
                    for (int q2 = 0; q2 <= q1; q2++) row[hl[q2]] -= coef * wp[q2];
                mags[hl[q1]] += fabs(coef * wp[q1]);
            }
        }
    }
    for (int i = 0; i < h; i++)
        for (int j = 0; j < i; j++) s[(long)j * h + i] = s[(long)i * h + j];
    bk_factor(h, s, L.permh, L.pivh, mags, &neg, &zero);
    info[14] = neg;
    if (zero) { info[0] = 3; info[1] = *n - zero; }
}

void ma27cd_(const int *n, const double *a, const int *la, const int *iw, const int *liw,
             double *w, const int *maxfrt, double *rhs, int *iw1, const int *nsteps,
             const int *icntl, int *info) {
    /* INFO is not written: IPOPT reads none of it, and before 3.14.14 passed 5 doubles */
    (void)n; (void)la; (void)liw; (void)maxfrt; (void)iw1; (void)nsteps; (void)icntl;
    (void)info;
    Layout L;
    read_header(&L, (int *)iw);
    int h = L.h;
    double *rh = w, *c = w + h, *y = w + 2 * h, scratch[BLOCK_MAX];
    for (int q = 0; q < h; q++) rh[q] = rhs[L.heavy[q]];
    for (int b = 0; b < L.nb; b++) {
        int k = L.bstart[b + 1] - L.bstart[b], hb = L.hstart[b + 1] - L.hstart[b];
        const double *m = a + L.aoff[b], *bb = m + (long)k * k;
        const int *nodes = L.light + L.bstart[b], *hl = L.hlist + L.hstart[b];
        for (int p = 0; p < k; p++) y[p] = rhs[nodes[p]];
        bk_solve(k, m, L.perml + L.bstart[b], L.pivl + L.bstart[b], y, scratch);
        for (int q = 0; q < hb; q++) {
            double sum = 0.0;
            for (int p = 0; p < k; p++) sum += bb[(long)p * hb + q] * y[p];
            rh[hl[q]] -= sum;
        }
    }
    bk_solve(h, a + L.s_at, L.permh, L.pivh, rh, c);
    for (int b = 0; b < L.nb; b++) {
        int k = L.bstart[b + 1] - L.bstart[b], hb = L.hstart[b + 1] - L.hstart[b];
        const double *m = a + L.aoff[b], *bb = m + (long)k * k;
        const int *nodes = L.light + L.bstart[b], *hl = L.hlist + L.hstart[b];
        for (int p = 0; p < k; p++) {
            double sum = 0.0;
            for (int q = 0; q < hb; q++) sum += bb[(long)p * hb + q] * rh[hl[q]];
            y[p] = rhs[nodes[p]] - sum;
        }
        bk_solve(k, m, L.perml + L.bstart[b], L.pivl + L.bstart[b], y, scratch);
        for (int p = 0; p < k; p++) rhs[nodes[p]] = y[p];
    }
    for (int q = 0; q < h; q++) rhs[L.heavy[q]] = rh[q];
}
