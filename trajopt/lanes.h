/* Lane operations of trajopt.lanes: TL_WIDTH doubles per GCC vector, and the operations that the
   generated kernels use on them with the bits of the scalar code (IEEE rounding lane by lane;
   sin and cos by a Cody-Waite reduction and FreeBSD's k_sin/k_cos, within 1 ulp of glibc).
   lanes.py puts this text at the top of every lane kernel's body. */
typedef double tl_vd __attribute__((vector_size(8 * TL_WIDTH)));
typedef long long tl_vi __attribute__((vector_size(8 * TL_WIDTH)));
#ifndef TRAJOPT_LANES
#define TRAJOPT_LANES
#define TL_SIGN (((tl_vi){0}) + (-0x7fffffffffffffffLL - 1))
#define TL_ONE ((tl_vi)(((tl_vd){0}) + 1.0))
#define TL_SEL(m, a, b) ((tl_vd)(((m) & (tl_vi)(a)) | (~(m) & (tl_vi)(b))))
#define TL_BOOL(m) ((tl_vd)((m) & TL_ONE))
#define TL_FABS(x) ((tl_vd)((tl_vi)(x) & ~TL_SIGN))
#define TL_FMIN(x, y) TL_SEL(((x) < (y)) | ((y) != (y)), x, y) /* C's fmin: NaN y gives x */
#define TL_FMAX(x, y) TL_SEL(((x) > (y)) | ((y) != (y)), x, y)
#define TL_SQRT(x) ({ tl_vd x_ = (x), r_; int l_; \
  for (l_ = 0; l_ < TL_WIDTH; ++l_) { r_[l_] = sqrt(x_[l_]); } \
  r_; })
/* sin and cos of x: n = rint(2x/pi), r = x - n pi/2 (pi/2 in three parts, the second step with
   its rounding error carried: FreeBSD e_rem_pio2.c), FreeBSD's k_sin/k_cos on r, the quadrant
   n mod 4 by swaps and signs. */
#define TL_SINCOS(x, s_out, c_out) do { \
  tl_vd x_ = (x), z_ = {0}, t_, fn_, y_, w_, r_, zz_, ww_, p_, s_, c_, h_, u_; tl_vi n_, sw_; \
  t_ = x_ * 6.36619772367581382433e-01 + 6755399441055744.0; \
  fn_ = t_ - 6755399441055744.0; \
  y_ = x_ - fn_ * 1.57079632673412561417e+00; \
  w_ = fn_ * 6.07710050630396597660e-11; \
  r_ = y_ - w_; \
  w_ = fn_ * 2.02226624879595063154e-21 - ((y_ - r_) - w_); \
  r_ = r_ - w_; \
  zz_ = r_ * r_; ww_ = zz_ * zz_; \
  p_ = 8.33333333332248946124e-03 + zz_ * (-1.98412698298579493134e-04 \
       + zz_ * 2.75573137070700676789e-06) + zz_ * ww_ * (-2.50507602534068634195e-08 \
       + zz_ * 1.58969099521155010221e-10); \
  s_ = r_ + (zz_ * r_) * (-1.66666666666666324348e-01 + zz_ * p_); \
  p_ = zz_ * (4.16666666666666019037e-02 + zz_ * (-1.38888888888741095749e-03 \
       + zz_ * 2.48015872894767294178e-05)) + ww_ * ww_ * (-2.75573143513906633035e-07 \
       + zz_ * (2.08757232129817482790e-09 + zz_ * -1.13596475577881948265e-11)); \
  h_ = 0.5 * zz_; u_ = (z_ + 1.0) - h_; \
  c_ = u_ + ((((z_ + 1.0) - u_) - h_) + zz_ * p_); \
  n_ = (tl_vi)t_ & 3; /* n mod 4 in the low mantissa bits of t_, negative n included */ \
  sw_ = (n_ & 1) != 0; \
  (s_out) = (tl_vd)((tl_vi)TL_SEL(sw_, c_, s_) ^ (((n_ == 2) | (n_ == 3)) & TL_SIGN)); \
  (c_out) = (tl_vd)((tl_vi)TL_SEL(sw_, s_, c_) ^ (((n_ == 1) | (n_ == 2)) & TL_SIGN)); \
} while (0)
#endif
