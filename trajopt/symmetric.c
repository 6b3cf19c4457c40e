/* Symmetric eigendecomposition: Householder reduction to tridiagonal form and the implicit QL
   method with its transformations accumulated (EISPACK's tred2 and tql2, in the form of the
   public-domain JAMA library), and the "absolute value" modification of a symmetric matrix.

   Only +, −, ×, ÷ and sqrt, which IEEE 754 rounds exactly: compiled without contraction
   (-ffp-contract=off) the results are the same bits on every x86-64, where LAPACK's would
   follow the BLAS kernels that the processor selects. */
#include <math.h>
#include <string.h>

#include "symmetric.h"

#define AT(M, i, j) (M)[(i) * n + (j)]

/* sqrt(a² + b²) without destructive overflow or underflow (no libm hypot: its variants differ). */
static double pythag(double a, double b) {
  double x = fabs(a), y = fabs(b);
  double big = x > y ? x : y, small = x > y ? y : x;
  if (big == 0.0) return 0.0;
  double r = small / big;
  return big * sqrt(1.0 + r * r);
}

/* V (symmetric, row-major) → the orthogonal transformation to tridiagonal form; d its diagonal,
   e its subdiagonal in e[1..n-1]. */
static void tred2(int n, double *V, double *d, double *e) {
  for (int j = 0; j < n; j++) d[j] = AT(V, n - 1, j);
  for (int i = n - 1; i > 0; i--) {
    double scale = 0.0, h = 0.0;
    for (int k = 0; k < i; k++) scale += fabs(d[k]);
    if (scale == 0.0) {
      e[i] = d[i - 1];
      for (int j = 0; j < i; j++) {
        d[j] = AT(V, i - 1, j);
        AT(V, i, j) = 0.0;
        AT(V, j, i) = 0.0;
      }
    } else {
      for (int k = 0; k < i; k++) {
        d[k] /= scale;
        h += d[k] * d[k];
      }
      double f = d[i - 1];
      double g = sqrt(h);
      if (f > 0) g = -g;
      e[i] = scale * g;
      h -= f * g;
      d[i - 1] = f - g;
      for (int j = 0; j < i; j++) e[j] = 0.0;
      for (int j = 0; j < i; j++) {
        f = d[j];
        AT(V, j, i) = f;
        g = e[j] + AT(V, j, j) * f;
        for (int k = j + 1; k <= i - 1; k++) {
          g += AT(V, k, j) * d[k];
          e[k] += AT(V, k, j) * f;
        }
        e[j] = g;
      }
      f = 0.0;
      for (int j = 0; j < i; j++) {
        e[j] /= h;
        f += e[j] * d[j];
      }
      double hh = f / (h + h);
      for (int j = 0; j < i; j++) e[j] -= hh * d[j];
      for (int j = 0; j < i; j++) {
        f = d[j];
        g = e[j];
        for (int k = j; k <= i - 1; k++) AT(V, k, j) -= (f * e[k] + g * d[k]);
        d[j] = AT(V, i - 1, j);
        AT(V, i, j) = 0.0;
      }
    }
    d[i] = h;
  }
  for (int i = 0; i < n - 1; i++) {
    AT(V, n - 1, i) = AT(V, i, i);
    AT(V, i, i) = 1.0;
    double h = d[i + 1];
    if (h != 0.0) {
      for (int k = 0; k <= i; k++) d[k] = AT(V, k, i + 1) / h;
      for (int j = 0; j <= i; j++) {
        double g = 0.0;
        for (int k = 0; k <= i; k++) g += AT(V, k, i + 1) * AT(V, k, j);
        for (int k = 0; k <= i; k++) AT(V, k, j) -= g * d[k];
      }
    }
    for (int k = 0; k <= i; k++) AT(V, k, i + 1) = 0.0;
  }
  for (int j = 0; j < n; j++) {
    d[j] = AT(V, n - 1, j);
    AT(V, n - 1, j) = 0.0;
  }
  AT(V, n - 1, n - 1) = 1.0;
  e[0] = 0.0;
}

/* The tridiagonal (d, e) of tred2 → its eigenvalues in d; V times the rotations, whose columns
   are then the eigenvectors. 0, or −1 when an eigenvalue did not converge in 30 sweeps (entries
   so large that their sums overflow). */
static int tql2(int n, double *V, double *d, double *e) {
  for (int i = 1; i < n; i++) e[i - 1] = e[i];
  e[n - 1] = 0.0;
  double f = 0.0, tst1 = 0.0;
  const double eps = 0x1p-52;
  for (int l = 0; l < n; l++) {
    double t = fabs(d[l]) + fabs(e[l]);
    if (t > tst1) tst1 = t;
    int m = l;
    while (m < n - 1 && !(fabs(e[m]) <= eps * tst1)) m++;
    if (m > l) {
      int iter = 0;
      do {
        if (++iter > 30) return -1;
        double g = d[l];
        double p = (d[l + 1] - g) / (2.0 * e[l]);
        double r = pythag(p, 1.0);
        if (p < 0) r = -r;
        d[l] = e[l] / (p + r);
        d[l + 1] = e[l] * (p + r);
        double dl1 = d[l + 1];
        double h = g - d[l];
        for (int i = l + 2; i < n; i++) d[i] -= h;
        f += h;
        p = d[m];
        double c = 1.0, c2 = 1.0, c3 = 1.0, s = 0.0, s2 = 0.0;
        double el1 = e[l + 1];
        for (int i = m - 1; i >= l; i--) {
          c3 = c2;
          c2 = c;
          s2 = s;
          g = c * e[i];
          h = c * p;
          r = pythag(p, e[i]);
          e[i + 1] = s * r;
          s = e[i] / r;
          c = p / r;
          p = c * d[i] - s * g;
          d[i + 1] = h + s * (c * g + s * d[i]);
          for (int k = 0; k < n; k++) {
            h = AT(V, k, i + 1);
            AT(V, k, i + 1) = s * AT(V, k, i) + c * h;
            AT(V, k, i) = c * AT(V, k, i) - s * h;
          }
        }
        p = -s * s2 * c3 * el1 * e[l] / dl1;
        e[l] = s * p;
        d[l] = c * p;
      } while (!(fabs(e[l]) <= eps * tst1));
    }
    d[l] += f;
    e[l] = 0.0;
  }
  return 0;
}

static void fail(int n, double *V, double *d) {
  for (int j = 0; j < n; j++) d[j] = NAN;
  for (int j = 0; j < n * n; j++) V[j] = NAN;
}

/* Eigenvalues d and eigenvectors (columns of V, row-major) of the symmetric matrix whose lower
   triangle is in V; e (n) is work. 0, or −1 (d and V then NaN) when that triangle holds a NaN
   or an infinity, or the iteration does not converge. */
int ts_eigen(int n, double *V, double *d, double *e) {
  if (n <= 0) return 0;
  for (int i = 0; i < n; i++) {
    for (int j = 0; j <= i; j++) {
      if (!isfinite(AT(V, i, j))) {
        fail(n, V, d);
        return -1;
      }
    }
  }
  tred2(n, V, d, e);
  if (tql2(n, V, d, e) != 0) {
    fail(n, V, d);
    return -1;
  }
  return 0;
}

/* A → V diag(max(|λ|, floor · max(1, max |λ|))) Vᵀ for A = V diag(λ) Vᵀ (its lower triangle
   read): the same eigenvectors, every eigenvalue at least that floor, positive definite.
   work holds 2n + n² doubles. Returns ts_eigen's code (A is NaN on −1). */
int ts_absolute(int n, double *A, double floor, double *work) {
  double *d = work, *e = work + n, *V = work + 2 * n;
  memcpy(V, A, sizeof(double) * n * n);
  int code = ts_eigen(n, V, d, e);
  if (code != 0) {
    for (int i = 0; i < n * n; i++) A[i] = NAN;
    return code;
  }
  double largest = 1.0;
  for (int k = 0; k < n; k++)
    if (fabs(d[k]) > largest) largest = fabs(d[k]);
  const double least = floor * largest;
  for (int k = 0; k < n; k++) {
    double w = fabs(d[k]);
    d[k] = w > least ? w : least;
  }
  for (int i = 0; i < n; i++) {
    for (int j = i; j < n; j++) {
      double s = 0.0;
      for (int k = 0; k < n; k++) s += AT(V, i, k) * d[k] * AT(V, j, k);
      AT(A, i, j) = s;
      AT(A, j, i) = s;
    }
  }
  return 0;
}
