/* MA27's four routines (HSL's Fortran interface, as IPOPT loads them through its option
   `hsllib`) over a symmetric indefinite LDL^T that sees the structure of an interior-point KKT
   system with dense constraint rows (schur.c). */
#ifndef TRAJOPT_SCHUR_H
#define TRAJOPT_SCHUR_H

void ma27id_(int *icntl, double *cntl);
void ma27ad_(const int *n, const int *nz, const int *irn, const int *icn, int *iw,
             const int *liw, int *ikeep, int *iw1, int *nsteps, const int *iflag,
             const int *icntl, const double *cntl, int *info, double *ops);
void ma27bd_(const int *n, const int *nz, const int *irn, const int *icn, double *a,
             const int *la, int *iw, const int *liw, const int *ikeep, const int *nsteps,
             int *maxfrt, int *iw1, const int *icntl, const double *cntl, int *info);
void ma27cd_(const int *n, const double *a, const int *la, const int *iw, const int *liw,
             double *w, const int *maxfrt, double *rhs, int *iw1, const int *nsteps,
             const int *icntl, int *info);

#endif
