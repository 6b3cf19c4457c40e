/* A persistent pool of threads that evaluates a compiled CasADi function over a batch.

   Protocol. A batch (a "job") is published by the caller under tp_mu: it writes tp_current,
   resets the counters and increments tp_generation. A worker that sees the generation change
   takes tp_mu, reads the generation and a copy of the job together, and joins the job only if
   its index is below the job's helper count. A joining worker is counted in tp_active; the
   caller waits until tp_active is 0, so a job never ends while a worker still writes into it,
   and the next job is not published before. A worker that was asleep or late for a job it was
   not part of reads only the newest job, under the lock, and so can never join a job twice or
   decrement tp_active for a job it did not join. Calls from several threads take turns
   (tp_call).

   Idle workers wait awake for TP_SPIN_US microseconds (spinning for 50 µs, then yielding the
   processor), then sleep on tp_cv. A forked child has none of its parent's workers and starts
   its own (pthread_atfork). */

#include "pool.h"

#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <time.h>

#ifndef TP_SPIN_US
#define TP_SPIN_US 1000.0
#endif

#if defined(__x86_64__) || defined(__i386__)
#define TP_PAUSE() __builtin_ia32_pause()
#elif defined(__aarch64__)
#define TP_PAUSE() __asm__ volatile("yield")
#else
#define TP_PAUSE() ((void)0)
#endif

typedef struct {
  tp_fn f;
  tp_checkout checkout;
  tp_release release;
  int m, chunk, helpers, n_in, n_out;
  const double* const* in;
  const tp_int* stride_in;
  double* const* out;
  const tp_int* nnz_out;
  tp_int sz_arg, sz_res, sz_iw, sz_w;
} tp_job;

static pthread_mutex_t tp_mu = PTHREAD_MUTEX_INITIALIZER;   /* guards tp_current, tp_sleepers */
static pthread_mutex_t tp_call = PTHREAD_MUTEX_INITIALIZER; /* one job at a time; tp_workers */
static pthread_cond_t tp_cv = PTHREAD_COND_INITIALIZER;
static pthread_once_t tp_once = PTHREAD_ONCE_INIT;
static tp_job tp_current;
static atomic_long tp_generation; /* changed under tp_mu only; read without it while spinning */
static atomic_long tp_next;       /* the first point not yet claimed in the current job */
static atomic_int tp_active;      /* workers of the current job that have not finished */
static atomic_int tp_failed;
static int tp_workers, tp_sleepers;

static void tp_child(void) {
  pthread_mutex_init(&tp_mu, 0);
  pthread_mutex_init(&tp_call, 0);
  pthread_cond_init(&tp_cv, 0);
  tp_workers = 0;
  tp_sleepers = 0;
}

static void tp_init(void) { pthread_atfork(0, 0, tp_child); }

static double tp_now_us(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec * 1e6 + (double)ts.tv_nsec * 1e-3;
}

/* Claim chunks of the job until none is left, with work arrays and a memory slot of our own. */
static void tp_work(const tp_job* j) {
  void* mem = malloc(sizeof(double*) * (size_t)(j->sz_arg + j->sz_res)
                     + sizeof(tp_int) * (size_t)j->sz_iw + sizeof(double) * (size_t)j->sz_w);
  if (!mem) {
    atomic_store(&tp_failed, 1);
    return;
  }
  const double** arg = (const double**)mem;
  double** res = (double**)(arg + j->sz_arg);
  tp_int* iw = (tp_int*)(res + j->sz_res);
  double* w = (double*)(iw + j->sz_iw);
  int slot = j->checkout ? j->checkout() : 0;
  for (;;) {
    long lo = atomic_fetch_add(&tp_next, j->chunk);
    if (lo >= j->m) break;
    long hi = lo + j->chunk < j->m ? lo + j->chunk : j->m;
    for (long k = lo; k < hi; ++k) {
      for (int i = 0; i < j->n_in; ++i) arg[i] = j->in[i] + k * j->stride_in[i];
      for (int i = 0; i < j->n_out; ++i) res[i] = j->out[i] + k * j->nnz_out[i];
      if (j->f(arg, res, iw, w, slot)) atomic_store(&tp_failed, 1);
    }
  }
  if (j->release) j->release(slot);
  free(mem);
}

typedef struct {
  int index;
  long generation;
} tp_start;

/* Wait until tp_generation differs from `seen`: awake for TP_SPIN_US, then asleep. */
static void tp_wait(long seen) {
  double since = tp_now_us(), waited = 0;
  for (int n = 1; atomic_load(&tp_generation) == seen; ++n) {
    if (n % 64 == 0 && (waited = tp_now_us() - since) > TP_SPIN_US) {
      pthread_mutex_lock(&tp_mu);
      ++tp_sleepers;
      while (atomic_load(&tp_generation) == seen) pthread_cond_wait(&tp_cv, &tp_mu);
      --tp_sleepers;
      pthread_mutex_unlock(&tp_mu);
      return;
    }
    if (waited > 50) sched_yield(); else TP_PAUSE();
  }
}

/* Worker `index` (0, 1, ...) joins the jobs that ask for more than `index` helpers. */
static void* tp_worker(void* arg) {
  tp_start start = *(tp_start*)arg;
  free(arg);
  long seen = start.generation;
  for (;;) {
    tp_wait(seen);
    pthread_mutex_lock(&tp_mu);
    seen = atomic_load(&tp_generation);
    tp_job job = tp_current;
    pthread_mutex_unlock(&tp_mu);
    if (start.index < job.helpers) {
      tp_work(&job);
      atomic_fetch_sub(&tp_active, 1);
    }
  }
  return 0;
}

/* Start workers until there are `wanted` (fewer if no more can be started); under tp_call. */
static void tp_grow(int wanted) {
  while (tp_workers < wanted) {
    tp_start* start = malloc(sizeof(tp_start));
    if (!start) return;
    pthread_mutex_lock(&tp_mu);
    *start = (tp_start){tp_workers, atomic_load(&tp_generation)};
    pthread_mutex_unlock(&tp_mu);
    pthread_t thread;
    pthread_attr_t attr;
    pthread_attr_init(&attr);
    pthread_attr_setdetachstate(&attr, PTHREAD_CREATE_DETACHED);
    int failed = pthread_create(&thread, &attr, tp_worker, start);
    pthread_attr_destroy(&attr);
    if (failed) {
      free(start);
      return;
    }
    ++tp_workers;
  }
}

int tp_run(tp_fn f, tp_checkout checkout, tp_release release, int threads, int m, int n_in,
           const double* const* in, const tp_int* stride_in, int n_out, double* const* out,
           const tp_int* nnz_out, tp_int sz_arg, tp_int sz_res, tp_int sz_iw, tp_int sz_w) {
  pthread_once(&tp_once, tp_init);
  pthread_mutex_lock(&tp_call);
  tp_grow(threads - 1);
  int helpers = threads - 1 < tp_workers ? threads - 1 : tp_workers;
  if (helpers < 0) helpers = 0;
  tp_job job = {f, checkout, release, m, (m + helpers) / (helpers + 1), helpers, n_in, n_out,
                in, stride_in, out, nnz_out, sz_arg, sz_res, sz_iw, sz_w};
  pthread_mutex_lock(&tp_mu);
  tp_current = job;
  atomic_store(&tp_next, 0);
  atomic_store(&tp_failed, 0);
  atomic_store(&tp_active, helpers);
  atomic_fetch_add(&tp_generation, 1);
  if (tp_sleepers) pthread_cond_broadcast(&tp_cv);
  pthread_mutex_unlock(&tp_mu);
  tp_work(&job);
  for (int n = 1; atomic_load(&tp_active) > 0; ++n) {
    if (n % 1024 == 0) sched_yield(); else TP_PAUSE();
  }
  int failed = atomic_load(&tp_failed);
  pthread_mutex_unlock(&tp_call);
  return failed;
}
