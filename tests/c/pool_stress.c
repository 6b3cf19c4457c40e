/* Stress driver for trajopt/pool.c: several threads run batches of different sizes on
   different thread counts at once, and every output is checked. Built with
   -fsanitize=thread by tests/test_pool.py, where a data race ends the run with an error. */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>

#include "pool.h"

enum { CALLERS = 4, ROUNDS = 150 };

/* y = 3 x + 1 through the work array, so a worker that wrote into another's memory shows. */
static int triple(const double** arg, double** res, tp_int* iw, double* w, int mem) {
  (void)mem;
  iw[0] = 3;
  w[0] = arg[0][0] * (double)iw[0];
  res[0][0] = w[0] + 1.0;
  res[1][0] = arg[0][1];
  return arg[0][0] < 0;
}

static int errors;
static pthread_mutex_t errors_mu = PTHREAD_MUTEX_INITIALIZER;

static void* caller(void* arg) {
  long id = (long)arg;
  static const int sizes[] = {1, 2, 3, 17, 64, 401};
  for (int round = 0; round < ROUNDS; ++round) {
    int m = sizes[(round + id) % 6], threads = 1 + (int)((round + id) % 4);
    double* in = malloc(sizeof(double) * 2 * (size_t)m);
    double* out0 = malloc(sizeof(double) * (size_t)m);
    double* out1 = malloc(sizeof(double) * (size_t)m);
    for (int k = 0; k < m; ++k) {
      in[2 * k] = (double)(k + 1000 * id + round);
      in[2 * k + 1] = -(double)k;
    }
    const double* ins[] = {in};
    double* outs[] = {out0, out1};
    tp_int stride_in[] = {2}, nnz_out[] = {1, 1};
    int failed = tp_run(triple, 0, 0, threads, m, 1, ins, stride_in, 2, outs, nnz_out, 1, 2, 1, 1);
    int bad = failed;
    for (int k = 0; k < m; ++k)
      bad |= out0[k] != 3.0 * in[2 * k] + 1.0 || out1[k] != in[2 * k + 1];
    if (bad) {
      pthread_mutex_lock(&errors_mu);
      ++errors;
      pthread_mutex_unlock(&errors_mu);
    }
    free(in);
    free(out0);
    free(out1);
  }
  return 0;
}

int main(void) {
  pthread_t threads[CALLERS];
  for (long i = 0; i < CALLERS; ++i) pthread_create(&threads[i], 0, caller, (void*)i);
  for (int i = 0; i < CALLERS; ++i) pthread_join(threads[i], 0);
  /* a failing point is reported */
  double in[] = {1.0, 0.0, -1.0, 0.0}, o0[2], o1[2];
  const double* ins[] = {in};
  double* outs[] = {o0, o1};
  tp_int stride_in[] = {2}, nnz_out[] = {1, 1};
  if (tp_run(triple, 0, 0, 2, 2, 1, ins, stride_in, 2, outs, nnz_out, 1, 2, 1, 1) != 1) ++errors;
  printf("%d wrong batches of %d\n", errors, CALLERS * ROUNDS);
  return errors != 0;
}
