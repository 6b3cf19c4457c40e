/* Symmetric eigendecomposition in plain scalar IEEE arithmetic (symmetric.c). */
#ifndef TRAJOPT_SYMMETRIC_H
#define TRAJOPT_SYMMETRIC_H

/* Eigenvalues d (n) and orthonormal eigenvectors, the columns of V (n × n, row-major), of the
   symmetric matrix whose lower triangle is given in V; e and the return value as in
   symmetric.c. */
int ts_eigen(int n, double *V, double *d, double *e);

/* A (n × n, symmetric, row-major) replaced by V |Λ|_floor Vᵀ; work holds 2n + n² doubles. */
int ts_absolute(int n, double *A, double floor, double *work);

#endif
