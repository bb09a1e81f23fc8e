// The lanes kernel (see lanes.hpp). Compiled with -ffp-contract=off -fno-math-errno
// -fopenmp-simd (CMakeLists.txt): no FMA contraction, so a lane loop vectorised at any width and
// the one-lane instance used at the surface perform the same IEEE operations.
//
// Every expression of the plant and the laws is written in the evaluation order of model.hpp /
// controllers.hpp (left to right); only subexpressions that are the same for the whole run (or
// for a regime: sigma is exactly 1 or 0 away from the surface) are computed once, with the same
// operations, so they carry the same bits. The differences to the scalar path are the math
// functions (own sin/cos/atan2 instead of glibc's, sqrt instead of hypot) and the order of the
// 5-term sum delta_k3 . d (sequential here, Eigen's order there).
#include "hsuv/lanes.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "hsuv/integrators.hpp"

#if defined(__GNUC__)
#define HSUV_INLINE inline __attribute__((always_inline))
#else
#define HSUV_INLINE inline
#endif

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(HSUV_NO_CLONES)
#define HSUV_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define HSUV_CLONES
#endif

#define HSUV_SIMD _Pragma("omp simd")
#define HSUV_UNROLL _Pragma("GCC unroll 16")

namespace hsuv {

namespace {

constexpr int W = LanesKernel::kLanes;

/// f(0), f(1), ..., f(n-1) written out (no loop left for the vectoriser of the lane loop).
template <class Fn, int... I>
HSUV_INLINE void unroll_impl(Fn&& f, std::integer_sequence<int, I...>) {
  (f(I), ...);
}
template <int N, class Fn>
HSUV_INLINE void unroll(Fn&& f) {
  unroll_impl(f, std::make_integer_sequence<int, N>{});
}
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Lane values: V = double (the one-lane instance) or vd (VW = 4 lanes of a group, GCC vector
// extensions: every operation is the element-wise IEEE operation, selects are mask blends, so a
// vector lane and the one-lane instance compute the same bits).
#ifndef HSUV_LANES_VW
#define HSUV_LANES_VW 4
#endif
constexpr int VW = HSUV_LANES_VW;  // lanes per vector value
typedef double vd __attribute__((vector_size(8 * VW)));
typedef long long vl __attribute__((vector_size(8 * VW)));
static_assert(LanesKernel::kLanes % VW == 0, "whole vectors per group");

template <class V>
using Mask = decltype(V{} < V{});  // bool, or a 64-bit integer vector of all-ones / zeros

template <class V>
HSUV_INLINE V splat(double x) {
  if constexpr (std::is_same_v<V, double>) {
    return x;
  } else {
    V r;
    for (int i = 0; i < VW; ++i) r[i] = x;
    return r;
  }
}
template <class V>
HSUV_INLINE V load(const double* p) {
  if constexpr (std::is_same_v<V, double>) {
    return *p;
  } else {
    V r;
    __builtin_memcpy(&r, p, sizeof r);
    return r;
  }
}
HSUV_INLINE void store(double* p, double v) { *p = v; }
HSUV_INLINE void store(double* p, vd v) { __builtin_memcpy(p, &v, sizeof v); }
template <class M>
HSUV_INLINE M mnot(M m) {
  if constexpr (std::is_arithmetic_v<M>) {
    return !m;
  } else {
    return ~m;
  }
}
/// Whether any lane of a mask is set.
template <class M>
HSUV_INLINE bool any_lane(M m) {
  if constexpr (std::is_arithmetic_v<M>) {
    return m;
  } else {
    bool r = false;
    for (int i = 0; i < VW; ++i) r |= m[i] != 0;
    return r;
  }
}
/// m ? a : b with both operands evaluated (a blend for vectors).
template <class M, class V>
HSUV_INLINE V sel(M m, V a, V b) {
  return m ? a : b;
}
HSUV_INLINE double vabs(double x) { return std::abs(x); }
HSUV_INLINE vd vabs(vd x) { return (vd)((vl)x & 0x7fffffffffffffffLL); }
HSUV_INLINE double vcopysign(double x, double y) { return std::copysign(x, y); }
HSUV_INLINE vd vcopysign(vd x, vd y) {
  constexpr long long sign = static_cast<long long>(0x8000000000000000ULL);
  return (vd)(((vl)x & ~sign) | ((vl)y & sign));
}
HSUV_INLINE double vsqrt(double x) { return std::sqrt(x); }
HSUV_INLINE vd vsqrt(vd x) {
  vd r;
  for (int i = 0; i < VW; ++i) r[i] = __builtin_sqrt(x[i]);  // one vsqrtpd
  return r;
}
template <class V>
HSUV_INLINE V clampv(V v, V lo, V hi) {  // std::clamp
  return sel(v < lo, lo, sel(hi < v, hi, v));
}
template <class V>
HSUV_INLINE V clampc(V v, double lo, double hi) {  // constant bounds
  return clampv(v, splat<V>(lo), splat<V>(hi));
}
template <class V>
HSUV_INLINE V maxv(V a, V b) {  // std::max
  return sel(a < b, b, a);
}

// ------------------------------------------------------------------------------------------------
// Branch-free math. Same operations in every lane and at every vector width.

/// sin and cos: Cody-Waite reduction by pi/2 (musl __rem_pio2 medium case, 33 + 53 bit pi/2)
/// with round-to-nearest by the 1.5 * 2^52 trick, then musl's __sin / __cos kernels (fdlibm
/// coefficients) with the reduction tail. Quadrant selection by comparisons (no integers).
/// Accurate to ~1 ulp for |x| < 2^20 pi/2.
template <class V>
HSUV_INLINE void lane_sincos(V x, V& s_out, V& c_out) {
  constexpr double toint = 6755399441055744.0;  // 1.5 * 2^52
  constexpr double invpio2 = 6.36619772367581382433e-01;
  constexpr double pio2_1 = 1.57079632673412561417e+00;
  constexpr double pio2_1t = 6.07710050650619224932e-11;
  const V fn = (x * invpio2 + toint) - toint;
  const V r = x - fn * pio2_1;
  const V w = fn * pio2_1t;
  const V a = r - w;
  const V y = (r - a) - w;
  const V z = a * a, w2 = z * z;
  constexpr double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                   S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                   S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  const V rs = S2 + z * (S3 + z * S4) + z * w2 * (S5 + z * S6);
  const V v = z * a;
  const V sn = a - ((z * (0.5 * y - v * rs) - y) - v * S1);
  constexpr double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                   C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                   C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  const V rc = z * (C1 + z * (C2 + z * C3)) + w2 * w2 * (C4 + z * (C5 + z * C6));
  const V hz = 0.5 * z, ww = 1.0 - hz;
  const V cs = ww + (((1.0 - ww) - hz) + (z * rc - a * y));
  const V q = fn - 4.0 * ((fn * 0.25 + toint) - toint);  // fn mod 4 in {-2, -1, 0, 1, 2}
  const auto odd = (q == 1.0) | (q == -1.0);
  const auto neg_s = (q == 2.0) | (q == -2.0) | (q == -1.0);
  const auto neg_c = (q == 1.0) | (q == 2.0) | (q == -2.0);
  const V s0 = sel(odd, cs, sn), c0 = sel(odd, sn, cs);
  s_out = sel(neg_s, -s0, s0);
  c_out = sel(neg_c, -c0, c0);
}

template <class V>
HSUV_INLINE V lane_sin(V x) {
  V s, c;
  lane_sincos(x, s, c);
  return s;
}

template <class V>
HSUV_INLINE V lane_cos(V x) {
  V s, c;
  lane_sincos(x, s, c);
  return c;
}

/// atan2: the ratio n/d = min/max(|x|, |y|) reduced as fdlibm's atan (0, atan(1/2), atan(1)
/// with their lo parts) with one division, fdlibm's 11-term polynomial, then the octant by
/// selects. Accurate to ~1-2 ulp.
template <class V>
HSUV_INLINE V lane_atan2(V y, V x) {
  const V ax = vabs(x), ay = vabs(y);
  const auto swap = ay > ax;
  const V n = sel(swap, ax, ay), d = sel(swap, ay, ax);
  const auto c1 = n >= 0.4375 * d, c2 = n >= 0.6875 * d;
  const V num = sel(c2, n - d, sel(c1, 2.0 * n - d, n));
  V den = sel(c2, n + d, sel(c1, 2.0 * d + n, d));
  den = sel(d == 0.0, splat<V>(1.0), den);
  const V u = num / den;
  const V hi = sel(c2, splat<V>(7.85398163397448278999e-01), sel(c1, splat<V>(4.63647609000806093515e-01), splat<V>(0.0)));
  const V lo = sel(c2, splat<V>(3.06161699786838301793e-17), sel(c1, splat<V>(2.26987774529616870924e-17), splat<V>(0.0)));
  const V z = u * u, w = z * z;
  const V s1 = z * (3.33333333333329318027e-01 +
                    w * (1.42857142725034663711e-01 +
                         w * (9.09088713343650656196e-02 +
                              w * (6.66107313738753120669e-02 +
                                   w * (4.97687799461593236017e-02 + w * 1.62858201153657823623e-02)))));
  const V s2 = w * (-1.99999999998764832476e-01 +
                    w * (-1.11111104054623557880e-01 +
                         w * (-7.69187620504482999495e-02 +
                              w * (-5.83357013379057348645e-02 + w * -3.65315727442169155270e-02))));
  V r = hi - ((u * (s1 + s2) - lo) - u);
  r = sel(swap, (1.57079632679489655800e+00 - r) + 6.12323399573676603587e-17, r);
  r = sel(x < 0.0, (3.1415926535897931160e+00 - r) + 1.2246467991473531772e-16, r);
  return vcopysign(r, y);
}

HSUV_INLINE double clampd(double v, double lo, double hi) { return v < lo ? lo : (hi < v ? hi : v); }  // std::clamp

// ------------------------------------------------------------------------------------------------
// Per-lane parameters, structure of arrays: v[field][lane].

enum Field : int {
  // plant (the true vehicle)
  P_T0, P_Tr, P_Cx,
  P_S, P_L, P_Cya, P_Cyd, P_Cyw, P_mza, P_mzd, P_mzw, P_m, P_xc, P_yc, P_Jz, P_G, P_mxc,  // as C_S .. C_Bw
  P_l11, P_l22, P_l26, P_l66, P_Bw, P_kappa, P_dmax, P_sat, E_rw, E_ra, E_xs,
  // plant medium constants, submerged (sigma = 1) and air (sigma = 0)
  PS_hrho, PS_dG, PS_i00, PS_i11, PS_i12, PS_i22, PS_rr,
  PA_hrho, PA_dG, PA_i00, PA_i11, PA_i12, PA_i22, PA_rr,
  // the plant's fixed-medium form (Model::FixedMedium), submerged then air: x_drag, x_weight,
  // x_vyw, x_ww, vy[5], vy_u, w[5], w_u
  PS_xd, PS_xw, PS_xvw, PS_xww, PS_vy0, PS_vy1, PS_vy2, PS_vy3, PS_vy4, PS_vyu, PS_w0, PS_w1, PS_w2, PS_w3, PS_w4, PS_wu,
  PA_xd, PA_xw, PA_xvw, PA_xww, PA_vy0, PA_vy1, PA_vy2, PA_vy3, PA_vy4, PA_vyu, PA_w0, PA_w1, PA_w2, PA_w3, PA_w4, PA_wu,
  // the controller's nominal model (C_S .. C_Bw in the order of P_S .. P_Bw)
  C_S, C_L, C_Cya, C_Cyd, C_Cyw, C_mza, C_mzd, C_mzw, C_m, C_xc, C_yc, C_Jz, C_G, C_mxc,
  C_l11, C_l22, C_l26, C_l66, C_Bw, C_lim, C_f11, C_f01, C_mode,
  CS_hrho, CS_dG, CS_i12, CS_i22, CS_rr,
  CA_hrho, CA_dG, CA_i12, CA_i22, CA_rr,
  // the controller model's fixed-medium pitch row: w[5], w_u (submerged, air)
  CS_w0, CS_w1, CS_w2, CS_w3, CS_w4, CS_wu,
  CA_w0, CA_w1, CA_w2, CA_w3, CA_w4, CA_wu,
  // the lane's current medium (select_medium: a lane in the vector group is never in the
  // crossing, and its regime only changes in the one-lane system): PS_ or PA_ values, no blends
  PC_i00, PC_i12, PC_i22, PC_rr,
  PC_xd, PC_xw, PC_xvw, PC_xww, PC_vy0, PC_vy1, PC_vy2, PC_vy3, PC_vy4, PC_vyu, PC_w0, PC_w1, PC_w2, PC_w3, PC_w4, PC_wu,
  CC_rr, CC_w0, CC_w1, CC_w2, CC_w3, CC_w4, CC_wu,
  // gains
  G_c, G_k, G_q, G_del, G_gam, G_phimax, G_kp, G_kd,
  // perturbation
  Q_df3, Q_dg3, Q_k1, Q_k2, Q_k3, Q_k4, Q_k5, Q_phiA, Q_phiW, Q_pw1, Q_pw2, Q_pw3, Q_pw4, Q_pw5,
  Q_ps1, Q_ps2, Q_ps3, Q_ps4, Q_ps5, Q_mb, Q_ma, Q_mw,
  NF
};

template <int N>
struct alignas(64) Par {
  double v[NF][N];
};

/// Copies lane l's medium constants of its regime (0 submerged, 2 air) into the PC_ / CC_ fields.
template <int N>
void select_medium(Par<N>& P, int l, double regime) {
  const bool air = regime == 2.0;
  auto pick = [&](int cur, int wet, int dry, bool dry_side) { P.v[cur][l] = dry_side ? P.v[dry][l] : P.v[wet][l]; };
  pick(PC_i00, PS_i00, PA_i00, air);
  pick(PC_i12, PS_i12, PA_i12, air);
  pick(PC_i22, PS_i22, PA_i22, air);
  pick(PC_rr, PS_rr, PA_rr, air);
  for (int j = 0; j < 16; ++j) pick(PC_xd + j, PS_xd + j, PA_xd + j, air);
  const double cmode = P.v[C_mode][l];
  const bool cair = cmode == 2.0 || (cmode == 1.0 && air);
  pick(CC_rr, CS_rr, CA_rr, cair);
  for (int j = 0; j < 6; ++j) pick(CC_w0 + j, CS_w0 + j, CA_w0 + j, cair);
}

/// Settings shared by all runs of a batch (no parameter name can change them).
struct Uniform {
  bool switch_model = false, paper = false, thrust_ramp = false;
  int cmodel = 0;     // 0 water, 1 scheduled, 2 air
  int switching = 1;  // 0 sign, 1 boundary layer, 2 saturation
  bool backstep = true, cdens = true, fade = true, pdens = true;
  bool structured = false, moment = false;
  int cmd = 0;  // 0 sine, 1 step, 2 smooth step
  double cmd_amp = 0, cmd_w = 0, cmd_off = 0, cmd_t0 = 0, cmd_dur = 1;
  double k1 = 1, k2 = 0.3;
  double inverse_scale[5] = {1, 1, 1, 1, 1}, weights[5] = {1, 1, 1, 1, 1};  // 1 / scale_j
  double dt = 1e-3, t_end = 10, v_min = 0.5, omega_max = 50, band = 0;
  double window = 0;  // start of the settling window of max_e1_settled: min(settle_after, t_end)
  StepperOptions so;
};

enum class LawV { AbsVec, AbsScal, Smc, Fl };
template <LawV L>
constexpr int kDim = L == LawV::AbsVec ? 13 : (L == LawV::AbsScal ? 9 : 8);
template <LawV L>
constexpr int kNc = kDim<L> - 8;

/// Medium constants at a wetted fraction, the operations of Model::medium and body_derivatives
/// (yc_inertia off) / pitch_channel.
struct MediumC {
  double hrho, dG, i00, i11, i12, i22, rr, B, l11, l22, l26, l66;
};
HSUV_INLINE MediumC medium_c(double sigma, bool paper, double rw, double ra, double m, double mxc, double Jz, double G,
                             double l11, double l22, double l26, double l66, double Bw) {
  MediumC c;
  const double rho = paper ? rw : ra + sigma * (rw - ra);
  c.l11 = sigma * l11;
  c.l22 = sigma * l22;
  c.l26 = sigma * l26;
  c.l66 = sigma * l66;
  c.B = sigma * Bw;
  const double m11 = m + c.l11, a = m + c.l22, b = mxc + c.l26, cc = Jz + c.l66;
  const double D = a * cc - b * b;
  const double det = m11 * D;
  c.i00 = D / det;
  c.i11 = m11 * cc / det;
  c.i12 = -m11 * b / det;
  c.i22 = m11 * a / det;
  c.hrho = 0.5 * rho;
  c.dG = G - c.B;
  c.rr = rho / rw;
  return c;
}

// ------------------------------------------------------------------------------------------------
// One evaluation of the closed loop for lane l: the scalar path's ClosedLoopSystem::rhs (and, with
// `sample`, the sample of begin_step: held = clamp(delta_cmd)). General = the one-lane instance,
// which also handles the crossing regime (sigma inside (0, 1)); the vector instance sees only
// regimes 0 and 2 (lanes are far from the surface), where the medium is a per-run constant.

/// The command theta_c(t) (the kind is the same for all runs: a uniform branch).
template <class V>
HSUV_INLINE V command_lane(const Uniform& u, V t) {
  if (u.cmd == 0) return u.cmd_off + u.cmd_amp * lane_sin(u.cmd_w * t);
  if (u.cmd == 1) return u.cmd_off + sel(t >= u.cmd_t0, splat<V>(u.cmd_amp), splat<V>(0.0));
  const V uu = clampc((t - u.cmd_t0) / u.cmd_dur, 0.0, 1.0);
  return u.cmd_off + u.cmd_amp * uu * uu * uu * (10.0 - 15.0 * uu + 6.0 * uu * uu);
}

template <LawV Law, bool Extra, int N, bool General, class V>
HSUV_INLINE void eval_lane(const Uniform& u, const Par<N>& p, int l, V t, const V* x, V regime, bool sample,
                           V& held, V* dx, V* theta_c = nullptr) {
#define F(name) load<V>(&p.v[name][l])
  const V vx = x[0], vy = x[1], w = x[2], th = x[3], x0 = x[4];
  const V v = vsqrt(vx * vx + vy * vy);
  const V alpha = -lane_atan2(vy, vx);
  V st, ct;
  lane_sincos(th, st, ct);
  // command and reference model
  const V tc = command_lane(u, t);
  if (theta_c != nullptr) *theta_c = tc;  // for the log row of a sample
  const V z1r = x[6], z2r = x[7];
  const V z2rd = -u.k1 * z1r - u.k2 * z2r + u.k1 * tc;
  const auto air = regime == 2.0;

  // --- the plant's medium in its regime
  V hrho = sel(air, F(PA_hrho), F(PS_hrho)), dG = sel(air, F(PA_dG), F(PS_dG));
  // A regime's constant: blended by the lane's regime in the one-lane instance, the lane's
  // current medium (select_medium) in the group.
#define MED(cur, wet, dry) [&] { if constexpr (General) return sel(air, F(dry), F(wet)); else return F(cur); }()
  V i00 = MED(PC_i00, PS_i00, PA_i00), i11 = sel(air, F(PA_i11), F(PS_i11));
  V i12 = MED(PC_i12, PS_i12, PA_i12), i22 = MED(PC_i22, PS_i22, PA_i22);
  V rr = MED(PC_rr, PS_rr, PA_rr);
  double MB = 0.0, sdot = 0.0;
  bool crossing = false;
  if constexpr (General) {
    static_assert(std::is_same_v<V, double>, "the crossing regime is one-lane only");
    if (regime == 1.0) {
      crossing = true;
      const double L = F(P_L), c = ct, xs = F(E_xs);
      double sigma, s_b = 0.0;
      if (std::abs(c) <= 1e-9) {
        sigma = (xs - x0) > 0.0 ? 1.0 : 0.0;
      } else {
        sigma = 0.5 + (xs - x0) / (L * std::abs(c));
        s_b = (c > 0.0 ? 1.0 : -1.0) * (sigma - 1.0) * L / 2.0;
        const double x0_dot = vx * c - vy * st;
        const double depth = xs - x0;
        sdot = (-x0_dot + depth * (st / c) * w) / (L * std::abs(c));
      }
      if (u.switch_model) sdot = 0.0;
      const MediumC mc = medium_c(sigma, u.paper, F(E_rw), F(E_ra), F(P_m), F(P_mxc), F(P_Jz), F(P_G), F(P_l11),
                                  F(P_l22), F(P_l26), F(P_l66), F(P_Bw));
      hrho = mc.hrho;
      dG = mc.dG;
      i00 = mc.i00;
      i11 = mc.i11;
      i12 = mc.i12;
      i22 = mc.i22;
      rr = mc.rr;
      MB = -s_b * mc.B * st;
    }
  }
  (void)crossing;

  // --- regressor d(x) (Model::regressor)
  const V d0 = vx * w, d1 = -v * v * alpha, d2 = -v * w, d3 = st, d4 = ct;

  // --- the law
  constexpr bool adaptive = Law == LawV::AbsVec || Law == LawV::AbsScal;
  if (adaptive || sample) {
    // the controller's immersion and medium
    const V cmode = F(C_mode);  // per lane (data)
    const auto cair = (cmode == 2.0) | ((cmode == 1.0) & air);
    V chrho = sel(cair, F(CA_hrho), F(CS_hrho)), cdG = sel(cair, F(CA_dG), F(CS_dG));
    V ci12 = sel(cair, F(CA_i12), F(CS_i12)), ci22 = sel(cair, F(CA_i22), F(CS_i22));
    V crr = [&] { if constexpr (General) return sel(cair, F(CA_rr), F(CS_rr)); else return F(CC_rr); }();
    double cMB = 0.0, csdot = 0.0;
    bool ckappa = false;
    if constexpr (General) {
      if (u.cmodel == 1 && crossing) {
        const double L = F(C_L), c = ct, xs = F(E_xs);
        double sigma, s_b = 0.0;
        if (std::abs(c) <= 1e-9) {
          sigma = (xs - x0) > 0.0 ? 1.0 : 0.0;
        } else {
          sigma = 0.5 + (xs - x0) / (L * std::abs(c));
          s_b = (c > 0.0 ? 1.0 : -1.0) * (sigma - 1.0) * L / 2.0;
        }
        if (!u.switch_model && !(std::abs(c) <= 1e-9)) {  // the plant's regime: the crossing
          const double x0_dot = vx * c - vy * st;
          const double depth = xs - x0;
          csdot = (-x0_dot + depth * (st / c) * w) / (L * std::abs(c));
        }
        const MediumC mc = medium_c(sigma, u.paper, F(E_rw), F(E_ra), F(C_m), F(C_mxc), F(C_Jz), F(C_G), F(C_l11),
                                    F(C_l22), F(C_l26), F(C_l66), F(C_Bw));
        chrho = mc.hrho;
        cdG = mc.dG;
        ci12 = mc.i12;
        ci22 = mc.i22;
        crr = mc.rr;
        cMB = -s_b * mc.B * st;
        ckappa = csdot != 0.0 && F(P_kappa) != 0.0;
      }
    }
    // The controller's pitch row: its fixed-medium form unless a scheduled model is in the
    // crossing (Model::pitch_channel).
    V f3, g3;
    bool general_ctrl = false;
    if constexpr (General) general_ctrl = u.cmodel == 1 && crossing;
    if (general_ctrl) {
      const V cq = chrho * v * v, cqv = chrho * v;
      const V cS = F(C_S), cL = F(C_L);
      V cFy = cq * cS * F(C_Cya) * alpha + cqv * cS * cL * F(C_Cyw) * w + cdG * st - F(C_m) * vx * w;
      V cMz = cq * cS * cL * F(C_mza) * alpha + cqv * cS * cL * cL * F(C_mzw) * w +
              F(C_G) * (F(C_yc) * ct + F(C_xc) * st);
      if constexpr (General) cMz += cMB;  // +-0 when not crossing: no change
      cMz = cMz - F(C_mxc) * vx * w;
      if constexpr (General) {
        if (ckappa) {
          const double ks = F(P_kappa) * csdot;
          cFy -= ks * (F(C_l22) * vy + F(C_l26) * w);
          cMz -= ks * (F(C_l26) * vy + F(C_l66) * w);
        }
      }
      (void)cMB;
      (void)ckappa;
      const V cYd = cq * cS * F(C_Cyd), cMd = cq * cS * cL * F(C_mzd);
      f3 = ci12 * cFy + ci22 * cMz;
      g3 = ci12 * cYd + ci22 * cMd;
    } else {
#define FMC(name) [&] { if constexpr (General) return sel(cair, F(CA_##name), F(CS_##name)); else return F(CC_##name); }()
      const V v2 = v * v;
      f3 = FMC(w0) * (v2 * alpha) + FMC(w1) * (v * w) + FMC(w2) * st + FMC(w3) * ct + FMC(w4) * (vx * w);
      g3 = FMC(wu) * v2;
#undef FMC
    }

    const V e1 = th - z1r, e2 = w - z2r;
    V numerator;
    V s = splat<V>(0.0);
    if constexpr (Law == LawV::Fl) {
      numerator = z2rd - f3 - F(G_kd) * e2 - F(G_kp) * e1;
    } else {
      s = F(G_c) * e1 + e2;
      // switching_value (the function is the same for all runs: a uniform branch)
      const V del = F(G_del);
      V lsw;
      if (u.switching == 1) {
        lsw = s / (vabs(s) + del);
      } else if (u.switching == 2) {
        lsw = clampc(s / del, -1.0, 1.0);
      } else {
        lsw = sel(s > 0.0, splat<V>(1.0), sel(s < 0.0, splat<V>(-1.0), splat<V>(0.0)));
      }
      if constexpr (Law == LawV::Smc) {
        numerator = z2rd - f3 - F(G_c) * e2 - F(G_k) * s - F(G_q) * lsw;
        (void)d0;
      } else {
        const V r = u.cdens ? crr : splat<V>(1.0);
        V dbar[5];
        constexpr int nc = kNc<Law>;
        if constexpr (Law == LawV::AbsVec) {
          dbar[0] = r * d0 * u.inverse_scale[0];
          dbar[1] = r * d1 * u.inverse_scale[1];
          dbar[2] = r * d2 * u.inverse_scale[2];
          dbar[3] = r * d3 * u.inverse_scale[3];
          dbar[4] = r * d4 * u.inverse_scale[4];
        } else {
          V sum = splat<V>(0.0);
          sum += u.weights[0] * d0 * u.inverse_scale[0];
          sum += u.weights[1] * d1 * u.inverse_scale[1];
          sum += u.weights[2] * d2 * u.inverse_scale[2];
          sum += u.weights[3] * d3 * u.inverse_scale[3];
          sum += u.weights[4] * d4 * u.inverse_scale[4];
          dbar[0] = r * sum;
        }
        V phi_term = splat<V>(0.0);
        unroll<nc>([&](int j) { phi_term += x[8 + j] * dbar[j]; });
        numerator = z2rd - f3 - F(G_c) * e2 - (u.backstep ? e1 : splat<V>(0.0)) - phi_term - F(G_k) * s -
                    F(G_q) * lsw;
        // invert
        const V limit = F(C_lim);
        const V qd = numerator * (1.0 / g3);  // as ModelBasedController::invert
        const V dcmd = sel(mnot(vabs(g3) > 1e-300), sel(numerator > 0.0, -limit, limit), clampv(qd, -limit, limit));
        if (sample) held = clampv(dcmd, -F(P_dmax), F(P_dmax));
        V mu = splat<V>(1.0);
        if (u.fade) mu = clampc((F(C_f11) - vabs(dcmd)) * F(C_f01), 0.0, 1.0);
        const V phimax = F(G_phimax);
        const V mg = mu * F(G_gam);
        // The projection only where an estimate is on its bound (AdaptiveBacksteppingSMC: rare).
        auto on_bound = mnot(vabs(x[8]) < phimax);
        unroll<nc>([&](int j) { on_bound = on_bound | mnot(vabs(x[8 + j]) < phimax); });
        const bool project = any_lane(on_bound);
        unroll<nc>([&](int j) {
          const V rate = mg * dbar[j] * s;
          const V xcj = x[8 + j];
          dx[8 + j] = project ? sel(((xcj >= phimax) & (rate > 0.0)) | ((xcj <= -phimax) & (rate < 0.0)),
                                    splat<V>(0.0), rate)
                              : rate;
        });
      }
    }
    if constexpr (!adaptive) {
      const V limit = F(C_lim);
      const V qd = numerator * (1.0 / g3);  // as ModelBasedController::invert
      const V dcmd = sel(mnot(vabs(g3) > 1e-300), sel(numerator > 0.0, -limit, limit), clampv(qd, -limit, limit));
      held = clampv(dcmd, -F(P_dmax), F(P_dmax));  // only reached with `sample`
    }
  }

  // --- the plant with the held elevator: the fixed-medium form in water and air, the general
  // forces in the crossing (Model::body_derivatives)
  const V ue = held;
  V n0, n1, n2;
  bool general_plant = false;
  if constexpr (General) general_plant = crossing;
  const V T0 = F(P_T0), Tr = F(P_Tr);
  const V T = u.thrust_ramp ? T0 + Tr * t : T0;
  if (general_plant) {
    const V q = hrho * v * v, qv = hrho * v;
    const V S = F(P_S), L = F(P_L), m = F(P_m);
    V Fx = T - q * S * F(P_Cx) - dG * ct + m * (vy * w + F(P_xc) * w * w);
    V Fy = q * S * F(P_Cya) * alpha + qv * S * L * F(P_Cyw) * w + dG * st - m * vx * w;
    V Mz = q * S * L * F(P_mza) * alpha + qv * S * L * L * F(P_mzw) * w + F(P_G) * (F(P_yc) * ct + F(P_xc) * st);
    if constexpr (General) Mz += MB;
    Mz = Mz - F(P_mxc) * vx * w;
    if constexpr (General) {
      if (sdot != 0.0 && F(P_kappa) != 0.0) {
        const double ks = F(P_kappa) * sdot;
        Fx -= ks * F(P_l11) * vx;
        Fy -= ks * (F(P_l22) * vy + F(P_l26) * w);
        Mz -= ks * (F(P_l26) * vy + F(P_l66) * w);
      }
    }
    const V Yd = q * S * F(P_Cyd), Md = q * S * L * F(P_mzd);
    n0 = i00 * Fx;
    n1 = i11 * Fy + i12 * Mz + (i11 * Yd + i12 * Md) * ue;
    n2 = i12 * Fy + i22 * Mz + (i12 * Yd + i22 * Md) * ue;
  } else {
#define FM(name) MED(PC_##name, PS_##name, PA_##name)
    const V v2 = v * v, tau0 = v2 * alpha, tau1 = v * w, tau4 = vx * w;
    n0 = i00 * T + FM(xd) * v2 + FM(xw) * ct + FM(xvw) * (vy * w) + FM(xww) * (w * w);
    n1 = FM(vy0) * tau0 + FM(vy1) * tau1 + FM(vy2) * st + FM(vy3) * ct + FM(vy4) * tau4 + FM(vyu) * v2 * ue;
    n2 = FM(w0) * tau0 + FM(w1) * tau1 + FM(w2) * st + FM(w3) * ct + FM(w4) * tau4 + FM(wu) * v2 * ue;
#undef FM
  }
  (void)MB;
  (void)sdot;
  // perturbation (Perturbation::apply)
  V accel = F(Q_df3) + F(Q_dg3) * ue;
  if constexpr (Extra) {
    accel += F(Q_k1) * d0 + F(Q_k2) * d1 + F(Q_k3) * d2 + F(Q_k4) * d3 + F(Q_k5) * d4;
    V dbp = splat<V>(0.0);
    dbp += F(Q_pw1) * d0 / F(Q_ps1);
    dbp += F(Q_pw2) * d1 / F(Q_ps2);
    dbp += F(Q_pw3) * d2 / F(Q_ps3);
    dbp += F(Q_pw4) * d3 / F(Q_ps4);
    dbp += F(Q_pw5) * d4 / F(Q_ps5);
    const V phiA = F(Q_phiA);
    const V add = phiA * lane_sin(F(Q_phiW) * t) * dbp;
    accel = sel(phiA != 0.0, accel + add, accel);
  }
  if (u.pdens) accel = rr * accel;  // every term scales with the density (Perturbation::apply)
  if constexpr (Extra) {
    const V Mdist = F(Q_mb) + F(Q_ma) * lane_sin(F(Q_mw) * t);
    const auto has = Mdist != 0.0;
    n1 = sel(has, n1 + i12 * Mdist, n1);
    n2 = sel(has, n2 + i22 * Mdist, n2);
  }
  n2 += accel;
  dx[0] = n0;
  dx[1] = n1;
  dx[2] = n2;
  dx[3] = w;
  dx[4] = vx * ct - vy * st;
  dx[5] = vx * st + vy * ct;
  dx[6] = z2r;
  dx[7] = z2rd;
#undef MED
#undef F
}

// ------------------------------------------------------------------------------------------------
// Streamed metrics (compute_metrics of scenario.cpp, one log row at a time).

enum AccField : int {
  A_has, A_t0, A_e0, A_d0, A_sq0, A_sq1, A_sq2, A_sp0, A_sp1, A_sp2, A_sqa, A_spa, A_mx0, A_mx1, A_mx2, A_maxe,
  A_maxd, A_eff, A_sat, A_chat, A_lout, A_ever, A_tn, A_tt, A_tne, A_tte, A_exit_t, A_exit_v, A_maxes, A_maxw,
  A_maxth, A_nonfin, NA
};

template <int N>
struct alignas(64) Acc {
  double v[NA][N];
};

template <int N>
void acc_reset(Acc<N>& a, int l) {
  for (int f = 0; f < NA; ++f) a.v[f][l] = 0.0;
  a.v[A_tn][l] = a.v[A_tt][l] = a.v[A_tne][l] = a.v[A_tte][l] = kInf;
  a.v[A_exit_t][l] = a.v[A_exit_v][l] = kNaN;
}

/// One log row (t, e1, delta_e, omega, theta, theta_c).
template <int N, class V>
HSUV_INLINE void acc_row(Acc<N>& a, int l, V t, V e1v, V d, V w, V th, V tc, const Uniform& u, V sat) {
  const double band = u.band;
  auto ld = [&](int f) { return load<V>(&a.v[f][l]); };
  auto put = [&](int f, V x) { store(&a.v[f][l], x); };
  const V zero = splat<V>(0.0);
  const V e = vabs(e1v);
  // The verdict's metrics. The state is checked finite after every step (else the run is redone
  // by the scalar path), so a kernel run counts only the non-finite values of these columns.
  put(A_maxes, sel(t >= u.window, maxv(ld(A_maxes), e), ld(A_maxes)));
  put(A_maxw, maxv(ld(A_maxw), vabs(w)));
  const V the = th - tc;
  put(A_maxth, maxv(ld(A_maxth), vabs(the)));
  const V probe = (t + e1v + d + w + the) * 0.0;  // NaN exactly when one of them is not finite
  put(A_nonfin, ld(A_nonfin) + sel(probe == 0.0, zero, splat<V>(1.0)));
  const V tn = ld(A_tne), tt = ld(A_tte);
  const auto seg0 = t < tn, le = t <= tt;
  const auto seg1 = mnot(seg0) & le, seg2 = mnot(seg0) & mnot(le);
  put(A_mx0, sel(seg0, maxv(ld(A_mx0), e), ld(A_mx0)));
  put(A_mx1, sel(seg1, maxv(ld(A_mx1), e), ld(A_mx1)));
  put(A_mx2, sel(seg2, maxv(ld(A_mx2), e), ld(A_mx2)));
  put(A_maxe, maxv(ld(A_maxe), e));
  put(A_maxd, maxv(ld(A_maxd), vabs(d)));
  const auto out = e > band;
  put(A_lout, sel(out, t, ld(A_lout)));
  put(A_ever, sel(out, splat<V>(1.0), ld(A_ever)));
  const auto has = ld(A_has) != 0.0;
  const V t0 = ld(A_t0), h = t - t0, e0 = ld(A_e0), d0 = ld(A_d0);
  const auto interval = has & (h > 0.0);
  const V wgt = 0.5 * h * (e0 * e0 + e1v * e1v);
  const V tm = 0.5 * (t0 + t);
  const auto sm0 = tm < tn, sle = tm <= tt;
  const auto sm1 = mnot(sm0) & sle, sm2 = mnot(sm0) & mnot(sle);
  put(A_sq0, ld(A_sq0) + sel(interval & sm0, wgt, zero));
  put(A_sq1, ld(A_sq1) + sel(interval & sm1, wgt, zero));
  put(A_sq2, ld(A_sq2) + sel(interval & sm2, wgt, zero));
  put(A_sp0, ld(A_sp0) + sel(interval & sm0, h, zero));
  put(A_sp1, ld(A_sp1) + sel(interval & sm1, h, zero));
  put(A_sp2, ld(A_sp2) + sel(interval & sm2, h, zero));
  put(A_sqa, ld(A_sqa) + sel(interval, wgt, zero));
  put(A_spa, ld(A_spa) + sel(interval, h, zero));
  const V weff = 0.5 * h * (d0 * d0 + d * d);
  put(A_eff, ld(A_eff) + sel(interval, weff, zero));
  put(A_sat, ld(A_sat) + sel(interval & (vabs(d0) >= sat), h, zero));
  const V dchat = vabs(d - d0);
  put(A_chat, ld(A_chat) + sel(has, dchat, zero));
  put(A_t0, t);
  put(A_e0, e1v);
  put(A_d0, d);
  put(A_has, splat<V>(1.0));
}

template <int N>
void acc_event(Acc<N>& a, int l, int index, int direction, double t, double speed) {
  if (direction > 0) {
    if (index == 0) a.v[A_tn][l] = std::min(a.v[A_tn][l], t);
    if (index == 2) a.v[A_tt][l] = std::min(a.v[A_tt][l], t);
    if (index == 1 && std::isnan(a.v[A_exit_t][l])) {
      a.v[A_exit_t][l] = t;
      a.v[A_exit_v][l] = speed;
    }
  }
  a.v[A_tne][l] = a.v[A_tn][l];
  a.v[A_tte][l] = a.v[A_tt][l];
}

/// compute_metrics puts the nose / tail split at the CB crossing when a run has a CB crossing but
/// no nose (tail) event: only known at the end of the run, so such a run is redone by the
/// scalar path (a run that ends inside the crossing).
template <int N>
bool acc_needs_rerun(const Acc<N>& a, int l) {
  const bool exit = std::isfinite(a.v[A_exit_t][l]);
  return exit && (!std::isfinite(a.v[A_tn][l]) || !std::isfinite(a.v[A_tt][l]));
}

template <int N>
Metrics acc_metrics(const Acc<N>& a, int l, double t_final, const double* final_public) {
  auto A = [&](int f) { return a.v[f][l]; };
  auto rms = [](double s, double T) { return T > 0.0 ? std::sqrt(s / T) : 0.0; };
  Metrics m;
  m.status = 0;
  m.rms_e1 = rms(A(A_sqa), A(A_spa));
  m.rms_e1_before = rms(A(A_sq0), A(A_sp0));
  m.rms_e1_during = rms(A(A_sq1), A(A_sp1));
  m.rms_e1_after = rms(A(A_sq2), A(A_sp2));
  m.max_e1 = A(A_maxe);
  m.max_e1_before = A(A_mx0);
  m.max_e1_during = A(A_mx1);
  m.max_e1_after = A(A_mx2);
  m.settling_time = A(A_ever) != 0.0 ? A(A_lout) : 0.0;
  m.control_effort = A(A_eff);
  m.chattering = A(A_chat);
  m.time_saturated = A(A_sat);
  m.max_delta = A(A_maxd);
  m.exit_time = A(A_exit_t);
  m.exit_speed = A(A_exit_v);
  m.t_final = t_final;
  m.max_e1_settled = A(A_maxes);
  m.max_omega = A(A_maxw);
  m.max_theta_error = A(A_maxth);
  m.non_finite = A(A_nonfin);
  for (int i = 0; i < 6; ++i) m.final_state[i] = final_public[i];
  return m;
}

// ------------------------------------------------------------------------------------------------

Uniform make_uniform(const ScenarioConfig& c, const std::vector<std::string>& names, double band) {
  Uniform u;
  u.switch_model = c.model.exit_model == ExitModel::Switch;
  u.paper = c.model.density == DensityMode::Paper;
  u.thrust_ramp = c.plant_vehicle.thrust.kind == Thrust::Kind::Ramp;
  const ControllerConfig& k = c.controller;
  const ControllerModel cm = resolve_controller_model(k.model, c.model.density);
  u.cmodel = cm == ControllerModel::Water ? 0 : (cm == ControllerModel::Scheduled ? 1 : 2);
  const Switching sw = k.kind == ControllerKind::AdaptiveBackstepping ? k.adaptive.gains.switching : k.sliding_mode.switching;
  u.switching = sw == Switching::Sign ? 0 : (sw == Switching::BoundaryLayer ? 1 : 2);
  u.backstep = k.adaptive.backstep;
  u.cdens = k.adaptive.density_scaled;
  u.fade = k.adaptive.saturation_fade;
  for (int j = 0; j < 5; ++j) {
    u.inverse_scale[j] = 1.0 / k.adaptive.scale[j];  // as AdaptiveBacksteppingSMC
    u.weights[j] = k.adaptive.weights[j];
  }
  const Perturbation& pt = c.perturbation;
  u.pdens = pt.density_scaled;
  bool structured = !pt.delta_k3.isZero(0.0) || pt.phi_amplitude != 0.0;
  bool moment = pt.moment_bias != 0.0 || pt.moment_amplitude != 0.0;
  for (const auto& n : names) {
    if (n.rfind("perturbation.delta_k3", 0) == 0 || n == "perturbation.phi_amplitude") structured = true;
    if (n == "perturbation.moment_bias" || n == "perturbation.moment_amplitude") moment = true;
  }
  u.structured = structured;
  u.moment = moment;
  const Command& cmd = c.command;
  u.cmd = cmd.kind == Command::Kind::Sine ? 0 : (cmd.kind == Command::Kind::Step ? 1 : 2);
  u.cmd_amp = cmd.amplitude;
  u.cmd_w = 2.0 * kPi * cmd.frequency;
  u.cmd_off = cmd.offset;
  u.cmd_t0 = cmd.t0;
  u.cmd_dur = cmd.duration;
  u.k1 = c.reference.k1;
  u.k2 = c.reference.k2;
  const SimulationOptions& o = c.options;
  u.dt = o.dt;
  u.t_end = o.t_end;
  u.v_min = o.v_min;
  u.omega_max = o.omega_max;
  u.band = band;
  u.window = std::min(c.verdict.settle_after, o.t_end);
  u.so.rtol = o.rtol;
  u.so.atol = o.atol;
  u.so.h_max = o.max_step;
  u.so.dt = o.dt;
  u.so.max_steps = o.max_steps;
  u.so.event_tol = o.event_tol;
  return u;
}

/// Run i's parameters into lane l (the operations of Model's constructor and of the medium).
template <int N>
void fill_params(Par<N>& P, int l, const ScenarioConfig& c, const Uniform& u) {
  auto set = [&](int f, double x) { P.v[f][l] = x; };
  const VehicleParams& p = c.plant_vehicle;
  const Environment& e = c.environment;
  set(P_T0, p.thrust.T0);
  set(P_Tr, p.thrust.rate);
  set(P_Cx, p.Cx);
  // S .. Bw of a vehicle from field `first` on (P_S or C_S: the same order)
  auto set_vehicle = [&](int first, const VehicleParams& vp) {
    const double G = vp.m * e.g, Bw = e.rho_water * e.g * vp.V;
    const double row[] = {vp.S,  vp.L,  vp.Cy_alpha, vp.Cy_delta, vp.Cy_omega, vp.mz_alpha,  vp.mz_delta,
                          vp.mz_omega, vp.m, vp.xc, vp.yc, vp.Jz, G, vp.m * vp.xc, vp.lambda11, vp.lambda22,
                          vp.lambda26, vp.lambda66, Bw};
    static_assert(sizeof row / sizeof row[0] == P_Bw - P_S + 1 && P_Bw - P_S == C_Bw - C_S, "P_S..P_Bw ~ C_S..C_Bw");
    for (int j = 0; j <= P_Bw - P_S; ++j) set(first + j, row[j]);
  };
  set_vehicle(P_S, p);
  const double G = p.m * e.g, Bw = e.rho_water * e.g * p.V;
  set(P_kappa, c.model.kappa);
  set(P_dmax, p.delta_max);
  set(P_sat, (1.0 - 1e-9) * p.delta_max);
  set(E_rw, e.rho_water);
  set(E_ra, e.rho_air);
  set(E_xs, e.x_s);
  for (int k = 0; k < 2; ++k) {
    const double sigma = k == 0 ? 1.0 : 0.0;
    const MediumC mc = medium_c(sigma, u.paper, e.rho_water, e.rho_air, p.m, p.m * p.xc, p.Jz, G, p.lambda11,
                                p.lambda22, p.lambda26, p.lambda66, Bw);
    const int b = k == 0 ? PS_hrho : PA_hrho;
    set(b + 0, mc.hrho);
    set(b + 1, mc.dG);
    set(b + 2, mc.i00);
    set(b + 3, mc.i11);
    set(b + 4, mc.i12);
    set(b + 5, mc.i22);
    set(b + 6, mc.rr);
  }
  // The fixed-medium coefficients are the scalar path's own (formed by Model).
  const Model plant_model(c.plant_vehicle, c.environment, c.model), ctrl_model(c.vehicle, c.environment, c.model);
  for (int k = 0; k < 2; ++k) {
    const double sigma = k == 0 ? 1.0 : 0.0;
    const Model::FixedMedium& fp = *plant_model.fixed_medium(sigma);
    const double plant_row[16] = {fp.x_drag, fp.x_weight, fp.x_vyw, fp.x_ww, fp.vy[0], fp.vy[1], fp.vy[2], fp.vy[3],
                                  fp.vy[4],  fp.vy_u,     fp.w[0],  fp.w[1], fp.w[2],  fp.w[3],  fp.w[4],  fp.w_u};
    for (int j = 0; j < 16; ++j) set((k == 0 ? PS_xd : PA_xd) + j, plant_row[j]);
    const Model::FixedMedium& fc = *ctrl_model.fixed_medium(sigma);
    const double ctrl_row[6] = {fc.w[0], fc.w[1], fc.w[2], fc.w[3], fc.w[4], fc.w_u};
    for (int j = 0; j < 6; ++j) set((k == 0 ? CS_w0 : CA_w0) + j, ctrl_row[j]);
  }
  const VehicleParams& n = c.vehicle;
  set_vehicle(C_S, n);
  const double Gc = n.m * e.g, Bwc = e.rho_water * e.g * n.V;
  set(C_lim, 1000.0 * n.delta_max);
  set(C_f11, 1.1 * n.delta_max);
  set(C_f01, 1.0 / (0.1 * n.delta_max));  // the fade gain, as AdaptiveBacksteppingSMC
  set(C_mode, static_cast<double>(u.cmodel));
  for (int k = 0; k < 2; ++k) {
    const double sigma = k == 0 ? 1.0 : 0.0;
    const MediumC mc = medium_c(sigma, u.paper, e.rho_water, e.rho_air, n.m, n.m * n.xc, n.Jz, Gc, n.lambda11,
                                n.lambda22, n.lambda26, n.lambda66, Bwc);
    const int b = k == 0 ? CS_hrho : CA_hrho;
    set(b + 0, mc.hrho);
    set(b + 1, mc.dG);
    set(b + 2, mc.i12);
    set(b + 3, mc.i22);
    set(b + 4, mc.rr);
  }
  const ControllerConfig& k = c.controller;
  const SlidingModeGains& g = k.kind == ControllerKind::AdaptiveBackstepping ? k.adaptive.gains : k.sliding_mode;
  set(G_c, g.c);
  set(G_k, g.k);
  set(G_q, g.q_s);
  set(G_del, g.delta);
  set(G_gam, k.adaptive.gamma);
  set(G_phimax, k.adaptive.phi_max);
  set(G_kp, k.feedback_linearization.kp);
  set(G_kd, k.feedback_linearization.kd);
  const Perturbation& pt = c.perturbation;
  set(Q_df3, pt.delta_f3);
  set(Q_dg3, pt.delta_g3);
  for (int j = 0; j < 5; ++j) {
    set(Q_k1 + j, pt.delta_k3[j]);
    set(Q_pw1 + j, pt.phi_weights[j]);
    set(Q_ps1 + j, pt.phi_scale[j]);
  }
  set(Q_phiA, pt.phi_amplitude);
  set(Q_phiW, pt.phi_omega);
  set(Q_mb, pt.moment_bias);
  set(Q_ma, pt.moment_amplitude);
  set(Q_mw, 2.0 * kPi * pt.moment_frequency);
}

LaneRunResult run_scalar(const ScenarioConfig& c, double band) {
  const Simulator sim = make_simulator(c);
  const SimulationResult r = sim.run(c.x0);
  LaneRunResult out;
  out.metrics = compute_metrics(r, c.plant_vehicle.delta_max, band, c.verdict.settle_after);
  out.message = r.message;
  out.scalar = true;
  return out;
}

/// Public state of a body state: v, alpha by the kernel's sqrt / atan2.
void public_of(const double* x, double* out) {
  out[0] = std::sqrt(x[0] * x[0] + x[1] * x[1]);
  out[1] = -lane_atan2(x[1], x[0]);
  for (int i = 2; i < 6; ++i) out[i] = x[i];
}

// ------------------------------------------------------------------------------------------------
// The group of W lanes.

template <LawV Law>
struct Group {
  static constexpr int D = kDim<Law>;
  const Uniform& u;
  Par<W> P;
  Acc<W> Ac;
  alignas(64) double X[D][W];
  alignas(64) double K[4][D][W];
  alignas(64) double Xs[D][W];
  alignas(64) double t[W], h[W], held[W], reg[W];
  bool active[W];
  long run_id[W];
  long steps[W];
  ScenarioConfig cfg[W];

  explicit Group(const Uniform& uu) : u(uu) {
    std::memset(&P, 0, sizeof P);
    for (int l = 0; l < W; ++l) {
      P.v[PS_i00][l] = P.v[PA_i00][l] = 1.0;
      P.v[E_rw][l] = 1.0;
      P.v[C_f01][l] = 1.0;
      for (int j = 0; j < 5; ++j) P.v[Q_ps1 + j][l] = 1.0;
      for (int i = 0; i < D; ++i) X[i][l] = 0.0;
      X[0][l] = 1.0;
      t[l] = h[l] = held[l] = reg[l] = 0.0;
      active[l] = false;
      run_id[l] = -1;
      steps[l] = 0;
      acc_reset(Ac, l);
    }
  }
};

/// The one-lane system at the surface: the integrator's own driver (events, exact re-steps) on
/// the kernel's right-hand side (General instance), so event handling is the scalar path's.
template <LawV Law>
struct LaneSystem : SystemBase {
  static constexpr int D = kDim<Law>;
  const Uniform& u;
  Par<1> P;
  Acc<1> Ac;
  Model plant;
  double held = 0.0, regime = 0.0, pending = 0.0;
  bool has_pending = false, handback = false, failed = false;

  LaneSystem(const Uniform& uu, const Group<Law>& g, int l)
      : u(uu), plant(g.cfg[l].plant_vehicle, g.cfg[l].environment, g.cfg[l].model) {
    for (int f = 0; f < NF; ++f) P.v[f][0] = g.P.v[f][l];
    for (int f = 0; f < NA; ++f) Ac.v[f][0] = g.Ac.v[f][l];
    held = g.held[l];
    regime = g.reg[l];
  }

  int dim() const { return D; }
  void rhs(double t, const StateVector& X, StateVector& dX) {
    double x[D], d[D];
    for (int i = 0; i < D; ++i) x[i] = X[i];
    double hd = held;
    eval_lane<Law, true, 1, true>(u, P, 0, t, x, regime, false, hd, d);
    for (int i = 0; i < D; ++i) dX[i] = d[i];
  }
  int num_events() const { return 3; }
  void event_values(double, const StateVector& X, double* g) const {
    const double half = 0.5 * P.v[P_L][0] * std::abs(lane_cos(X[3]));
    const double hh = X[4] - P.v[E_xs][0];
    g[0] = hh + half;
    g[1] = hh;
    g[2] = hh - half;
  }
  int event_direction(int) const { return 0; }
  EventAction on_event(int i, double t, StateVector& X, int direction) {
    acc_event(Ac, 0, i, direction, t, std::sqrt(X[0] * X[0] + X[1] * X[1]));
    double next = regime;
    if (u.switch_model) {
      if (i != 1) return EventAction::Continue;
      next = direction > 0 ? 2.0 : 0.0;
      if (next == regime) return EventAction::Continue;
      plant.apply_switch_jump(X.data(), next == 2.0);
    } else {
      if (i == 1) return EventAction::Continue;
      if (i == 0) next = direction > 0 ? 1.0 : 0.0;
      if (i == 2) next = direction > 0 ? 2.0 : 1.0;
      if (next == regime) return EventAction::Continue;
    }
    pending = next;
    has_pending = true;
    return EventAction::Restart;
  }
  void begin_step(double t, const StateVector& X) { sample_and_row(t, X); }
  void sample_and_row(double t, const StateVector& X) {
    double x[D], d[D];
    for (int i = 0; i < D; ++i) x[i] = X[i];
    double tc;
    eval_lane<Law, true, 1, true>(u, P, 0, t, x, regime, true, held, d, &tc);
    acc_row(Ac, 0, t, x[3] - x[6], held, x[2], x[3], tc, u, P.v[P_sat][0]);
  }
  template <class Stepper>
  bool on_step(const Stepper& s) {
    if (has_pending) {
      regime = pending;
      has_pending = false;
    }
    const StateVector& X = s.x();
    const double v = std::sqrt(X[0] * X[0] + X[1] * X[1]);
    if (v < u.v_min || std::abs(X[2]) > u.omega_max) {
      failed = true;
      return false;
    }
    if (regime != 1.0 && far(X[0], X[1], X[4], P.v[P_L][0], P.v[E_xs][0], u.dt) && s.t() < u.t_end) {
      handback = true;
      return false;
    }
    return true;
  }
  static bool far(double vx, double vy, double x0, double L, double xs, double dt) {
    // No event function can change sign within the next step: |g| >= |x0 - xs| - L/2 and the
    // step moves x0 by at most h (|k1| + |k2| + |k3| + |k4|) ~ 4 dt v (dense output included).
    const double margin = 0.5 * L + 1.0 + 16.0 * dt * (std::abs(vx) + std::abs(vy));
    return std::abs(x0 - xs) > margin;
  }
};

template <LawV Law, bool Extra>
HSUV_CLONES void step_group(Group<Law>& g) {
  constexpr int D = kDim<Law>;
  using V = vd;
  const Uniform u = g.u;
  // VW lanes at a time (vd; 8 spills on AVX2 and is 2.5x slower), the 4 stages and the update of Rk4 in registers
  for (int l = 0; l < W; l += VW) {
    V x0[D], k[4][D], x[D];
    for (int i = 0; i < D; ++i) x0[i] = load<V>(&g.X[i][l]);
    const V t = load<V>(&g.t[l]), hh = load<V>(&g.h[l]), reg = load<V>(&g.reg[l]);
    // stage 1 at the accepted point, with the sample (held = clamp(delta_cmd)) and the log row
    V hd = load<V>(&g.held[l]);
    V tc;
    eval_lane<Law, Extra, W, false>(u, g.P, l, t, x0, reg, true, hd, k[0], &tc);
    store(&g.held[l], hd);
    acc_row(g.Ac, l, t, x0[3] - x0[6], hd, x0[2], x0[3], tc, u, load<V>(&g.P.v[P_sat][l]));
    for (int s = 1; s < 4; ++s) {
      const V c = s == 3 ? hh : 0.5 * hh;  // t0 + 0.5 h, t0 + h: the stage times of Rk4
      const V ts = t + c;
      for (int i = 0; i < D; ++i) x[i] = x0[i] + c * k[s - 1][i];
      V hs = hd;
      eval_lane<Law, Extra, W, false>(u, g.P, l, ts, x, reg, false, hs, k[s]);
    }
    const V h6 = hh / 6.0;
    for (int i = 0; i < D; ++i)
      store(&g.X[i][l], x0[i] + h6 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]));
  }
}

}  // namespace

// ------------------------------------------------------------------------------------------------

std::string lanes_config_reason(const ScenarioConfig& c) {
  const SimulationOptions& o = c.options;
  if (o.integrator != IntegratorKind::Rk4) return "the integrator is DOPRI5 (the lanes kernel is RK4 only)";
  if (o.control_period > 0.0) return "a control_period is set (the lanes kernel holds the control over each step)";
  if (o.continuous_control()) return "control_hold is continuous (the lanes kernel holds the control over each step)";
  if (!o.t_eval.empty()) return "t_eval is set (the lanes kernel streams metrics, no output grid)";
  if (c.model.yc_inertia) return "model.yc_inertia is on";
  const ControllerKind k = c.controller.kind;
  if (k != ControllerKind::AdaptiveBackstepping && k != ControllerKind::SlidingMode &&
      k != ControllerKind::FeedbackLinearization)
    return "the controller is open loop or PID (the lanes kernel runs feedback_linearization, smc, adaptive_backstepping_smc)";
  if (c.command.kind == Command::Kind::Table || c.command.kind == Command::Kind::Function)
    return "the command is a table or a function (the lanes kernel runs sine, step, smooth_step)";
  const Perturbation& p = c.perturbation;
  if (p.delta_f3_fn || p.delta_g3_fn || p.moment_fn) return "the perturbation has a function of time";
  if (c.plant_vehicle.thrust.kind == Thrust::Kind::Table || c.vehicle.thrust.kind == Thrust::Kind::Table)
    return "the thrust is a table";
  if (c.plant_vehicle.thrust.kind != c.vehicle.thrust.kind) return "plant and controller thrust kinds differ";
  if (c.plant_vehicle.actuator_tau > 0.0) return "the actuator has a lag (actuator_tau > 0)";
  if (std::isfinite(c.plant_vehicle.delta_rate_max)) return "the actuator has a rate limit (delta_rate_max)";
  if (o.t_end / o.dt + 64.0 > static_cast<double>(o.max_steps)) return "max_steps may be reached";
  return "";
}

std::string lanes_unsupported_reason(const ScenarioConfig& base, const std::vector<std::string>& names) {
  (void)names;  // per-run values are checked per run (non-vectorisable runs go to the scalar path)
  return lanes_config_reason(base);
}

struct LanesKernel::Impl {
  template <LawV Law>
  static void run(const LanesKernel& K, const std::function<long()>& next,
                  const std::function<void(long, ScenarioConfig&)>& build,
                  const std::function<void(long, const LaneRunResult&)>& done,
                  const std::function<void(long, const std::exception&)>& failed) {
    constexpr int D = kDim<Law>;
    const Uniform u = make_uniform(K.base_, {}, K.settle_band_);
    Uniform uu = u;
    uu.structured = K.perturb_structured_;
    uu.moment = K.perturb_moment_;
    auto g_ptr = std::make_unique<Group<Law>>(uu);
    Group<Law>& g = *g_ptr;
    bool exhausted = false;

    auto finish_lane = [&](int l, const LaneRunResult& r) {
      const long id = g.run_id[l];
      g.active[l] = false;
      g.run_id[l] = -1;
      g.h[l] = 0.0;
      done(id, r);
    };
    auto scalar_lane = [&](int l) {  // the run did not reach t_end in the kernel: the scalar path's answer
      const long id = g.run_id[l];
      g.active[l] = false;
      g.run_id[l] = -1;
      g.h[l] = 0.0;
      try {
        done(id, run_scalar(g.cfg[l], K.settle_band_));
      } catch (const std::exception& e) {
        failed(id, e);
      }
    };
    auto final_row = [&](int l) {  // append_final: the sample and row at t_end, then the metrics
      LaneSystem<Law> sys(g.u, g, l);
      StateVector X(D);
      for (int i = 0; i < D; ++i) X[i] = g.X[i][l];
      sys.sample_and_row(g.t[l], X);
      if (acc_needs_rerun(sys.Ac, 0)) {
        scalar_lane(l);
        return;
      }
      double pub[6], x[D];
      for (int i = 0; i < D; ++i) x[i] = g.X[i][l];
      public_of(x, pub);
      LaneRunResult r;
      r.metrics = acc_metrics(sys.Ac, 0, g.t[l], pub);
      r.n_steps = g.steps[l];
      finish_lane(l, r);
    };
    auto fill = [&](int l) {
      while (!exhausted) {
        const long id = next();
        if (id < 0) {
          exhausted = true;
          return;
        }
        try {
          ScenarioConfig& c = g.cfg[l];
          c = K.base_;
          build(id, c);
          const std::shared_ptr<const Controller> ctrl = make_controller(c);  // validates the gains
          if (!lanes_config_reason(c).empty() || !c.x0.allFinite() || !(c.x0[0] > c.options.v_min)) {
            done(id, run_scalar(c, K.settle_band_));  // throws for an invalid x0, as the scalar path
            continue;
          }
          const Model plant(c.plant_vehicle, c.environment, c.model);
          fill_params(g.P, l, c, g.u);
          const Vector6 xb = Model::to_body(c.x0);
          for (int i = 0; i < 6; ++i) g.X[i][l] = xb[i];
          g.X[6][l] = c.x0[3];
          g.X[7][l] = c.x0[2];
          double xc[kMaxStateDim] = {};
          ctrl->initial_states(xc);
          for (int j = 0; j < D - 8; ++j) g.X[8 + j][l] = xc[j];
          g.t[l] = 0.0;
          g.h[l] = 0.0;
          g.held[l] = 0.0;
          g.reg[l] = static_cast<double>(static_cast<int>(plant.regime_of(c.x0[4], c.x0[3])));
          select_medium(g.P, l, g.reg[l]);
          g.steps[l] = 0;
          acc_reset(g.Ac, l);
          g.run_id[l] = id;
          g.active[l] = true;
          return;
        } catch (const std::exception& e) {
          failed(id, e);
        }
      }
    };
    auto surface = [&](int l) {  // integrate the lane through the surface on the one-lane system
      LaneSystem<Law> sys(g.u, g, l);
      StateVector X0(D);
      for (int i = 0; i < D; ++i) X0[i] = g.X[i][l];
      Rk4 stepper;
      const IntegrationResult r = integrate(stepper, sys, g.t[l], X0, g.u.t_end, g.u.so);
      g.steps[l] += r.n_steps;
      for (int f = 0; f < NA; ++f) g.Ac.v[f][l] = sys.Ac.v[f][0];
      g.held[l] = sys.held;
      g.reg[l] = sys.regime;
      select_medium(g.P, l, g.reg[l]);
      for (int i = 0; i < D; ++i) g.X[i][l] = stepper.x()[i];
      g.t[l] = stepper.t();
      if (sys.handback) return;
      if (r.status == IntegrationStatus::Success) {
        final_row(l);
      } else {
        scalar_lane(l);
      }
    };

    for (;;) {
      int n_active = 0;
      for (int l = 0; l < W; ++l) {
        if (!g.active[l]) fill(l);
        // a lane that may reach the surface in its next step goes through the one-lane system
        while (g.active[l] &&
               (g.reg[l] == 1.0 || !LaneSystem<Law>::far(g.X[0][l], g.X[1][l], g.X[4][l], g.P.v[P_L][l],
                                                         g.P.v[E_xs][l], g.u.dt))) {
          surface(l);
          if (!g.active[l]) fill(l);
        }
        if (g.active[l]) {
          ++n_active;
          const double remaining = g.u.t_end - g.t[l];
          g.h[l] = remaining <= g.u.dt * (1.0 + 1e-9) ? remaining : g.u.dt;
        } else {
          g.h[l] = 0.0;
        }
      }
      if (n_active == 0) break;
      if (g.u.structured || g.u.moment)
        step_group<Law, true>(g);
      else
        step_group<Law, false>(g);
      for (int l = 0; l < W; ++l) {
        if (!g.active[l]) continue;
        const double remaining = g.u.t_end - g.t[l];
        const bool lands = remaining <= g.u.dt * (1.0 + 1e-9);
        g.t[l] = lands ? g.u.t_end : g.t[l] + g.h[l];
        ++g.steps[l];
        double zero = 0.0;  // x * 0 is NaN exactly for a non-finite x: one test, no branch per entry
        for (int i = 0; i < D; ++i) zero += g.X[i][l] * 0.0;
        const bool finite = zero == 0.0;
        const double v = std::sqrt(g.X[0][l] * g.X[0][l] + g.X[1][l] * g.X[1][l]);
        if (!finite || v < g.u.v_min || std::abs(g.X[2][l]) > g.u.omega_max) {
          scalar_lane(l);
          continue;
        }
        if (lands) final_row(l);
      }
    }
  }
};

LanesKernel::LanesKernel(const ScenarioConfig& base, const std::vector<std::string>& names, double settle_band)
    : base_(base), settle_band_(settle_band) {
  const std::string why = lanes_unsupported_reason(base, names);
  if (!why.empty()) throw std::invalid_argument("engine 'lanes': the scenario is not vectorisable: " + why);
  const Uniform u = make_uniform(base, names, settle_band);
  perturb_structured_ = u.structured;
  perturb_moment_ = u.moment;
}

void LanesKernel::run(const std::function<long()>& next, const std::function<void(long, ScenarioConfig&)>& build,
                      const std::function<void(long, const LaneRunResult&)>& done,
                      const std::function<void(long, const std::exception&)>& failed) const {
  const ControllerConfig& k = base_.controller;
  if (k.kind == ControllerKind::AdaptiveBackstepping) {
    if (k.adaptive.regressor == AdaptiveRegressor::Vector)
      Impl::run<LawV::AbsVec>(*this, next, build, done, failed);
    else
      Impl::run<LawV::AbsScal>(*this, next, build, done, failed);
  } else if (k.kind == ControllerKind::SlidingMode) {
    Impl::run<LawV::Smc>(*this, next, build, done, failed);
  } else {
    Impl::run<LawV::Fl>(*this, next, build, done, failed);
  }
}

LaneRunResult LanesKernel::run_one(const ScenarioConfig& config) const {
  bool given = false;
  LaneRunResult out;
  std::string error;
  run([&]() -> long { if (given) return -1; given = true; return 0; },
      [&](long, ScenarioConfig& c) { c = config; c.validate(); },
      [&](long, const LaneRunResult& r) { out = r; },
      [&](long, const std::exception& e) { error = e.what(); });
  if (!error.empty()) throw std::invalid_argument(error);
  return out;
}

}  // namespace hsuv
