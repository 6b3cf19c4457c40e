/* The thread pool of trajopt.pool: one compiled CasADi function over a batch of points. */
#ifndef TRAJOPT_POOL_H
#define TRAJOPT_POOL_H

typedef long long tp_int;
typedef int (*tp_fn)(const double** arg, double** res, tp_int* iw, double* w, int mem);
typedef int (*tp_checkout)(void);
typedef void (*tp_release)(int mem);

/* Evaluate f at the m points (row k of input i at in[i] + k stride_in[i], 0 for an input every
   point shares; row k of output i at out[i] + k nnz_out[i])
   on up to `threads` threads, the caller's included (fewer if no more can be started). Safe to
   call from any number of threads at once: the calls take turns. sz_* are f's work sizes.
   Returns 0 on success, 1 if a point failed (or work memory could not be had). */
int tp_run(tp_fn f, tp_checkout checkout, tp_release release, int threads, int m, int n_in,
           const double* const* in, const tp_int* stride_in, int n_out, double* const* out,
           const tp_int* nnz_out, tp_int sz_arg, tp_int sz_res, tp_int sz_iw, tp_int sz_w);

#endif
