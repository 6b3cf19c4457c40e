/* lanes.h on its own, built with -Wall -Wextra -Werror and -DTL_WIDTH=2, 4 or 8: every macro on
   that many lanes against the scalar C it stands for. Prints the number of lanes that differ by more than the allowance
   (0 ulp for the IEEE operations, 1 ulp for sin and cos) and exits 1 if any. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "lanes.h"

static long long ulps(double a, double b) {
  long long ia, ib;
  memcpy(&ia, &a, sizeof ia);
  memcpy(&ib, &b, sizeof ib);
  if (ia < 0) ia = (long long)0x8000000000000000ULL - ia;
  if (ib < 0) ib = (long long)0x8000000000000000ULL - ib;
  return ia > ib ? ia - ib : ib - ia;
}

int main(void) {
  static const double args[8] = {0.0, -0.0, 1e-300, -2.5, 3.14159, 1e5, -7.85398163, 0.7};
  tl_vd x, y, s, c, mn, mx, ab, sq;
  int k, l, bad = 0;
  for (k = 0; k < 8; k += TL_WIDTH) { /* the eight arguments, TL_WIDTH at a time */
    for (l = 0; l < TL_WIDTH; ++l) {
      x[l] = args[k + l];
      y[l] = k + l == 3 ? NAN : 1.0 - args[k + l];
    }
    TL_SINCOS(x, s, c);
    mn = TL_FMIN(x, y);
    mx = TL_FMAX(x, y);
    ab = TL_FABS(x);
    sq = TL_SQRT(ab);
    for (l = 0; l < TL_WIDTH; ++l) {
      bad += ulps(s[l], sin(x[l])) > 1 || ulps(c[l], cos(x[l])) > 1;
      bad += ulps(mn[l], fmin(x[l], y[l])) != 0 || ulps(mx[l], fmax(x[l], y[l])) != 0;
      bad += ulps(ab[l], fabs(x[l])) != 0 || ulps(sq[l], sqrt(fabs(x[l]))) != 0;
    }
  }
  printf("%d lanes differ\n", bad);
  return bad != 0;
}
