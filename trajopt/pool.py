"""A compiled Function evaluated over a batch by a persistent pool of C threads.

CasADi's ``map(m, "thread", k)`` starts k threads at every call. On the 2-CPU machine a batch of
40 points of ``dual_arm_reach`` then runs barely faster on two threads than on one: waking the
second processor and its cold caches cost about as much as half the batch. The pool's workers
live as long as the process. After a batch they wait for the next one awake for
:data:`SPIN_US` µs (spinning for the first 50 µs, then yielding the processor to any other
thread that wants it, so that processes sharing the machine lose little), then sleep on a
condition variable. The calling thread takes its share of the points too, and the call releases
the GIL (ctypes). Each point is evaluated by the same code with its own work arrays (and its own
memory slot, for Functions that keep state), so the results do not depend on the number of
threads. Batches from several Python threads take turns; a call that cannot start another
thread runs on those it has.

A forked child has none of its parent's threads: it starts its own workers (``pthread_atfork``).
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import casadi as ca
import numpy as np

from trajopt.codegen import build_library

SPIN_US = 1000  # how long an idle worker waits awake before it sleeps, µs

_SOURCE = r"""
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <time.h>
#if defined(__x86_64__) || defined(__i386__)
#define TP_PAUSE() __builtin_ia32_pause()
#elif defined(__aarch64__)
#define TP_PAUSE() __asm__ volatile("yield")
#else
#define TP_PAUSE() ((void)0)
#endif

typedef long long tp_int;
typedef int (*tp_fn)(const double**, double**, tp_int*, double*, int);
typedef int (*tp_checkout)(void);
typedef void (*tp_release)(int);

typedef struct {
  tp_fn f; tp_checkout checkout; tp_release release;
  int m, chunk, helpers, n_in, n_out;
  const double* const* in; const tp_int* nnz_in; double* const* out; const tp_int* nnz_out;
  tp_int sz_arg, sz_res, sz_iw, sz_w;
} tp_job;

static pthread_mutex_t tp_mu = PTHREAD_MUTEX_INITIALIZER, tp_call = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t tp_cv = PTHREAD_COND_INITIALIZER;
static pthread_once_t tp_once = PTHREAD_ONCE_INIT;
static tp_job tp_current;
static atomic_long tp_generation, tp_next;
static atomic_int tp_active, tp_failed;
static int tp_workers, tp_sleepers;
static const double tp_spin_us = SPIN;

/* A forked child has only the forking thread: no workers, and locks that no one holds. */
static void tp_child(void) {
  pthread_mutex_init(&tp_mu, 0); pthread_mutex_init(&tp_call, 0); pthread_cond_init(&tp_cv, 0);
  tp_workers = 0; tp_sleepers = 0;
}
static void tp_init(void) { pthread_atfork(0, 0, tp_child); }

static double tp_now_us(void) {
  struct timespec ts; clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

/* Claim chunks of the current job until none is left. */
static void tp_work(const tp_job* j) {
  void* mem = malloc(sizeof(double*) * (j->sz_arg + j->sz_res) + sizeof(tp_int) * j->sz_iw
                     + sizeof(double) * j->sz_w);
  if (!mem) { atomic_store(&tp_failed, 1); return; }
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
      for (int i = 0; i < j->n_in; ++i) arg[i] = j->in[i] + k * j->nnz_in[i];
      for (int i = 0; i < j->n_out; ++i) res[i] = j->out[i] + k * j->nnz_out[i];
      if (j->f(arg, res, iw, w, slot)) atomic_store(&tp_failed, 1);
    }
  }
  if (j->release) j->release(slot);
  free(mem);
}

typedef struct { long index, generation; } tp_start;

/* Worker `index` (0, 1, ...) joins the jobs that ask for more than `index` helpers, from the
   first one after `generation` (the count when it was created: it may start running later). */
static void* tp_worker(void* start) {
  long index = ((tp_start*)start)->index, seen = ((tp_start*)start)->generation;
  free(start);
  for (;;) {
    long g = atomic_load(&tp_generation);
    double since = tp_now_us(), waited = 0;
    for (int n = 0; g == seen; g = atomic_load(&tp_generation)) {
      if (++n % 64 == 0 && (waited = tp_now_us() - since) > tp_spin_us) {
        pthread_mutex_lock(&tp_mu);
        ++tp_sleepers;
        while ((g = atomic_load(&tp_generation)) == seen) pthread_cond_wait(&tp_cv, &tp_mu);
        --tp_sleepers;
        pthread_mutex_unlock(&tp_mu);
        break;
      }
      if (waited > 50) sched_yield(); else TP_PAUSE();  /* past 50 µs, give way to others */
    }
    seen = g;
    if (index < tp_current.helpers) {
      tp_work(&tp_current);
      atomic_fetch_sub(&tp_active, 1);
    }
  }
  return 0;
}

/* Evaluate f at the m points (row k of input i at in[i] + k nnz_in[i], likewise the outputs)
   on up to `threads` threads, the caller's included (fewer if no more can be started); one
   batch at a time. 0 on success, 1 if a point failed. */
int tp_run(tp_fn f, tp_checkout checkout, tp_release release, int threads, int m, int n_in,
           const double* const* in, const tp_int* nnz_in, int n_out, double* const* out,
           const tp_int* nnz_out, tp_int sz_arg, tp_int sz_res, tp_int sz_iw, tp_int sz_w) {
  pthread_once(&tp_once, tp_init);
  pthread_mutex_lock(&tp_call);
  while (tp_workers < threads - 1) {
    pthread_t t; pthread_attr_t attr;
    tp_start* start = malloc(sizeof(tp_start));
    if (!start) break;
    *start = (tp_start){tp_workers, atomic_load(&tp_generation)};
    pthread_attr_init(&attr);
    pthread_attr_setdetachstate(&attr, PTHREAD_CREATE_DETACHED);
    int failed = pthread_create(&t, &attr, tp_worker, start);
    pthread_attr_destroy(&attr);
    if (failed) { free(start); break; }
    ++tp_workers;
  }
  int helpers = threads - 1 < tp_workers ? threads - 1 : tp_workers;
  tp_current = (tp_job){f, checkout, release, m, (m + helpers) / (helpers + 1), helpers, n_in,
                        n_out, in, nnz_in, out, nnz_out, sz_arg, sz_res, sz_iw, sz_w};
  atomic_store(&tp_next, 0);
  atomic_store(&tp_failed, 0);
  atomic_store(&tp_active, helpers);
  atomic_fetch_add(&tp_generation, 1);
  pthread_mutex_lock(&tp_mu);
  if (tp_sleepers) pthread_cond_broadcast(&tp_cv);
  pthread_mutex_unlock(&tp_mu);
  tp_work(&tp_current);
  for (int n = 1; atomic_load(&tp_active) > 0; ++n) {
    if (n % 1024 == 0) sched_yield(); else TP_PAUSE();
  }
  int failed = atomic_load(&tp_failed);
  pthread_mutex_unlock(&tp_call);
  return failed;
}
"""


@functools.cache
def _pool() -> ctypes.CDLL | None:
    """The pool's library (built once into the kernel cache); None when it cannot be built."""
    code = _SOURCE.replace("SPIN;", f"{float(SPIN_US)!r};", 1)
    library, _ = build_library("trajopt_pool", code, ("-O2", "-pthread"), _open)
    if library is not None:
        p, i32, i64 = ctypes.c_void_p, ctypes.c_int, ctypes.c_longlong
        library.tp_run.argtypes = [p, p, p, i32, i32, i32, p, p, i32, p, p, i64, i64, i64, i64]
        library.tp_run.restype = i32
    return library


def _open(library: Path) -> ctypes.CDLL | None:
    try:
        return ctypes.CDLL(str(library))
    except OSError:
        return None


class ThreadedBatch:
    """``fn`` (compiled, from ``library``) over batches on ``threads`` threads of the pool.

    Args:
        fn: a Function loaded from ``library`` by :func:`~trajopt.codegen.compile_functions`.
        library: its shared library.
        threads: threads per call, the caller's included (≥ 2).
    """

    def __init__(self, fn: ca.Function, library: Path, threads: int) -> None:
        pool = _pool()
        if pool is None:
            raise OSError("the thread pool could not be built")
        self._run = pool.tp_run
        lib = ctypes.CDLL(str(library))
        name = fn.name()
        self._symbols = [ctypes.cast(getattr(lib, s), ctypes.c_void_p) if hasattr(lib, s)
                         else None for s in (name, f"{name}_checkout", f"{name}_release")]
        if self._symbols[0] is None:
            raise OSError(f"{library} has no function {name}")
        self.threads = threads
        self.n_in, self.n_out = fn.n_in(), fn.n_out()
        self.nnz_in = [fn.nnz_in(i) for i in range(self.n_in)]
        self.nnz_out = [fn.nnz_out(i) for i in range(self.n_out)]
        i64 = ctypes.c_longlong
        self._nnz_in = (i64 * self.n_in)(*self.nnz_in)
        self._nnz_out = (i64 * self.n_out)(*self.nnz_out)
        self._sizes = (fn.sz_arg(), fn.sz_res(), fn.sz_iw(), fn.sz_w())

    def __call__(self, *inputs: np.ndarray) -> list[np.ndarray]:
        m = inputs[0].shape[0]
        ins = [np.ascontiguousarray(x, dtype=float).reshape(m, n)
               for x, n in zip(inputs, self.nnz_in, strict=True)]
        outs = [np.empty((m, n)) for n in self.nnz_out]
        ptr = ctypes.c_void_p
        status = self._run(*self._symbols, self.threads, m, self.n_in,
                           (ptr * self.n_in)(*[x.ctypes.data for x in ins]), self._nnz_in,
                           self.n_out, (ptr * self.n_out)(*[r.ctypes.data for r in outs]),
                           self._nnz_out, *self._sizes)
        if status:
            raise RuntimeError(f"evaluating a batch of {m} points failed")
        return outs


def available() -> bool:
    """Whether the pool can run here (its library builds)."""
    return _pool() is not None
