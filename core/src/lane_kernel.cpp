// The lane kernel: W candidates advance in lockstep, one SIMD lane each, structure of arrays.
// Written once over hn::ScalableTag<double>; foreach_target.h compiles it for every x86 target
// Highway knows (AVX3_DL, AVX3, AVX2, SSE4, SSSE3 and the EMU128 baseline) and
// HWY_DYNAMIC_DISPATCH picks the best one the CPU has at run time. No intrinsics, no -march.
//
// Determinism: the lanes use only exactly rounded Add/Sub/Mul/Div, integer shift/subtract and
// IfThenElse, in the operation order of EhaPlant::derivative and rk4_step, and the library is
// built with -ffp-contract=off (core/CMakeLists.txt), so GCC never fuses a multiply and an add
// in one target and not in another: every target, and the scalar path, give the same bits.

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "lane_kernel.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include "lane_kernel.hpp"

HWY_BEFORE_NAMESPACE();
namespace ehatune::detail {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using D = hn::ScalableTag<double>;
using V = hn::Vec<D>;

/// Plant state of one vector of lanes.
struct Lanes6 {
  V xv, vv, p1, p2, xp, vp;
};

/// The coefficients of one vector of lanes (EhaPlant::Coefficients, per lane).
struct Coef {
  V Ps, Pr, Kv, Ci, Ce, A, xs, Vline, beta, B, Ks, wn2, tzw, invM, dsq;
};

HWY_INLINE Coef LoadCoef(D d, const LaneBlock& b, std::size_t i) {
  // (no lambda: GCC would not give it the target's attributes)
  return Coef{hn::Load(d, &b.coef[kCoPs][i]),        hn::Load(d, &b.coef[kCoPr][i]),
              hn::Load(d, &b.coef[kCoKv][i]),        hn::Load(d, &b.coef[kCoCi][i]),
              hn::Load(d, &b.coef[kCoCe][i]),        hn::Load(d, &b.coef[kCoA][i]),
              hn::Load(d, &b.coef[kCoXs][i]),        hn::Load(d, &b.coef[kCoVline][i]),
              hn::Load(d, &b.coef[kCoBeta][i]),      hn::Load(d, &b.coef[kCoB][i]),
              hn::Load(d, &b.coef[kCoKs][i]),        hn::Load(d, &b.coef[kCoWnSq][i]),
              hn::Load(d, &b.coef[kCoTwoZetaWn][i]), hn::Load(d, &b.coef[kCoInvM][i]),
              hn::Load(d, &b.coef[kCoDeltaSq][i])};
}

/// inverse_fourth_root (eha_plant.hpp) in lanes: exponent-bit guess, four Newton steps.
HWY_INLINE V InverseFourthRoot(D d, V x) {
  const hn::RebindToUnsigned<D> du;
  const auto magic = hn::Set(du, 0x4feb0a3d70a3d800ULL);
  V y = hn::BitCast(d, hn::Sub(magic, hn::ShiftRight<2>(hn::BitCast(du, x))));
  const V c125 = hn::Set(d, 1.25);
  const V xq = hn::Mul(hn::Set(d, -0.25), x);
  for (int i = 0; i < 4; ++i) {
    const V y2 = hn::Mul(y, y);
    const V b = hn::Mul(xq, y);
    const V a = hn::Mul(c125, y);
    const V y4 = hn::Mul(y2, y2);
    y = hn::Add(a, hn::Mul(b, y4));
  }
  return y;
}

/// Friction of each lane by its own plant (libm exp/tanh, scalar per lane).
HWY_INLINE V Friction(D d, const LaneBlock& b, std::size_t i, V vp) {
  HWY_ALIGN double v[LaneBlock::kCapacity];
  hn::Store(vp, d, v);
  for (std::size_t k = 0; k < hn::Lanes(d); ++k) v[k] = b.plants[i + k]->friction(v[k]);
  return hn::Load(d, v);
}

/// EhaPlant::derivative, operation for operation.
HWY_INLINE Lanes6 Derivative(D d, const Coef& c, const Lanes6& s, V u, V ff) {
  const auto forward = hn::Ge(s.xv, hn::Zero(d));
  const V dpa = hn::IfThenElse(forward, hn::Sub(c.Ps, s.p1), hn::Sub(s.p1, c.Pr));
  const V dpb = hn::IfThenElse(forward, hn::Sub(s.p2, c.Pr), hn::Sub(c.Ps, s.p2));
  const V kx = hn::Mul(c.Kv, s.xv);
  const V q1 = hn::Mul(hn::Mul(kx, dpa), InverseFourthRoot(d, hn::Add(hn::Mul(dpa, dpa), c.dsq)));
  const V q2 = hn::Mul(hn::Mul(kx, dpb), InverseFourthRoot(d, hn::Add(hn::Mul(dpb, dpb), c.dsq)));
  const V q12 = hn::Mul(c.Ci, hn::Sub(s.p1, s.p2));
  const V v1 = hn::Add(c.Vline, hn::Mul(c.A, hn::Add(c.xs, s.xp)));
  const V v2 = hn::Add(c.Vline, hn::Mul(c.A, hn::Sub(c.xs, s.xp)));
  const V g = hn::Div(c.beta, hn::Mul(v1, v2));
  const V avp = hn::Mul(c.A, s.vp);
  const V out1 = hn::Add(hn::Add(q12, hn::Mul(c.Ce, s.p1)), avp);
  const V in2 = hn::Sub(hn::Add(avp, q12), hn::Mul(c.Ce, s.p2));
  Lanes6 dx;
  dx.xv = s.vv;
  dx.vv = hn::Sub(hn::Mul(c.wn2, hn::Sub(u, s.xv)), hn::Mul(c.tzw, s.vv));
  dx.p1 = hn::Mul(hn::Mul(g, v2), hn::Sub(q1, out1));
  dx.p2 = hn::Mul(hn::Mul(g, v1), hn::Sub(in2, q2));
  dx.xp = s.vp;
  const V force =
      hn::Sub(hn::Sub(hn::Mul(c.A, hn::Sub(s.p1, s.p2)), hn::Mul(c.B, s.vp)), hn::Mul(c.Ks, s.xp));
  dx.vp = hn::Mul(hn::Sub(force, ff), c.invM);
  return dx;
}

/// `x + a k`, per component (the RK4 stage states).
HWY_INLINE Lanes6 Stage(const Lanes6& x, V a, const Lanes6& k) {
  return Lanes6{hn::Add(x.xv, hn::Mul(a, k.xv)), hn::Add(x.vv, hn::Mul(a, k.vv)),
                hn::Add(x.p1, hn::Mul(a, k.p1)), hn::Add(x.p2, hn::Mul(a, k.p2)),
                hn::Add(x.xp, hn::Mul(a, k.xp)), hn::Add(x.vp, hn::Mul(a, k.vp))};
}

/// `x + h/6 (((k1 + 2 k2) + 2 k3) + k4)` for one component (rk4_step's order).
HWY_INLINE V Combine(V x, V h6, V two, V k1, V k2, V k3, V k4) {
  return hn::Add(
      x, hn::Mul(h6, hn::Add(hn::Add(hn::Add(k1, hn::Mul(two, k2)), hn::Mul(two, k3)), k4)));
}

/// Everything one vector of lanes carries through the step loop.
struct LaneVector {
  Lanes6 x;
  Coef c;
  V u;
  V ended;
  std::size_t first;  // first lane index
};

HWY_INLINE LaneVector LoadVector(D d, const LaneBlock& b, std::size_t i) {
  return LaneVector{
      Lanes6{hn::Load(d, b.x[0] + i), hn::Load(d, b.x[1] + i), hn::Load(d, b.x[2] + i),
             hn::Load(d, b.x[3] + i), hn::Load(d, b.x[4] + i), hn::Load(d, b.x[5] + i)},
      LoadCoef(d, b, i), hn::Load(d, b.u + i), hn::Load(d, b.ended + i), i};
}

HWY_INLINE void StoreVector(D d, const LaneVector& v, LaneBlock& b) {
  const std::size_t i = v.first;
  hn::Store(v.x.xv, d, b.x[0] + i);
  hn::Store(v.x.vv, d, b.x[1] + i);
  hn::Store(v.x.p1, d, b.x[2] + i);
  hn::Store(v.x.p2, d, b.x[3] + i);
  hn::Store(v.x.xp, d, b.x[4] + i);
  hn::Store(v.x.vp, d, b.x[5] + i);
  hn::Store(v.ended, d, b.ended + i);
}

HWY_INLINE V Force(D d, const LaneBlock& b, const LaneVector& v, const Lanes6& s) {
  return b.friction ? Friction(d, b, v.first, s.vp) : hn::Zero(d);
}

/// One RK4 step of the active lanes of `v` (step number `j`, 1-based); returns whether any lane
/// is still active afterwards.
HWY_INLINE bool Step(D d, const LaneBlock& b, LaneVector& v, V h, V hh, V h6, V two, V step_no) {
  const auto active = hn::Eq(v.ended, hn::Zero(d));
  const Lanes6& x = v.x;
  const Lanes6 k1 = Derivative(d, v.c, x, v.u, Force(d, b, v, x));
  const Lanes6 s2 = Stage(x, hh, k1);
  const Lanes6 k2 = Derivative(d, v.c, s2, v.u, Force(d, b, v, s2));
  const Lanes6 s3 = Stage(x, hh, k2);
  const Lanes6 k3 = Derivative(d, v.c, s3, v.u, Force(d, b, v, s3));
  const Lanes6 s4 = Stage(x, h, k3);
  const Lanes6 k4 = Derivative(d, v.c, s4, v.u, Force(d, b, v, s4));
  Lanes6 next;
  next.xv = Combine(x.xv, h6, two, k1.xv, k2.xv, k3.xv, k4.xv);
  next.vv = Combine(x.vv, h6, two, k1.vv, k2.vv, k3.vv, k4.vv);
  next.p1 = Combine(x.p1, h6, two, k1.p1, k2.p1, k3.p1, k4.p1);
  next.p2 = Combine(x.p2, h6, two, k1.p2, k2.p2, k3.p2, k4.p2);
  next.xp = Combine(x.xp, h6, two, k1.xp, k2.xp, k3.xp, k4.xp);
  next.vp = Combine(x.vp, h6, two, k1.vp, k2.vp, k3.vp, k4.vp);
  // Inert lanes keep their state; active ones take the step.
  v.x.xv = hn::IfThenElse(active, next.xv, x.xv);
  v.x.vv = hn::IfThenElse(active, next.vv, x.vv);
  v.x.p1 = hn::IfThenElse(active, next.p1, x.p1);
  v.x.p2 = hn::IfThenElse(active, next.p2, x.p2);
  v.x.xp = hn::IfThenElse(active, next.xp, x.xp);
  v.x.vp = hn::IfThenElse(active, next.vp, x.vp);
  // End stop or non-finite x_p: `|x_p| < x_s` is false (NaN compares false).
  const auto inside = hn::Lt(hn::Abs(v.x.xp), v.c.xs);
  const auto hit = hn::AndNot(inside, active);
  v.ended = hn::IfThenElse(hit, step_no, v.ended);
  return !hn::AllFalse(d, hn::AndNot(hit, active));
}

void AdvanceLanes(LaneBlock& b) {
  const D d;
  const std::size_t n = hn::Lanes(d);
  const V h = hn::Set(d, b.h);
  const V hh = hn::Set(d, 0.5 * b.h);
  const V h6 = hn::Set(d, b.h / 6.0);
  const V two = hn::Set(d, 2.0);
  const std::size_t vectors = (b.lanes + n - 1) / n;
  std::size_t i = 0;
  // Two vectors in flight: their dependency chains interleave and hide the latencies.
  for (; i + 2 <= vectors; i += 2) {
    LaneVector a = LoadVector(d, b, i * n);
    LaneVector c = LoadVector(d, b, (i + 1) * n);
    bool live_a = !hn::AllFalse(d, hn::Eq(a.ended, hn::Zero(d)));
    bool live_c = !hn::AllFalse(d, hn::Eq(c.ended, hn::Zero(d)));
    for (std::size_t j = 1; j <= b.steps && (live_a || live_c); ++j) {
      const V step_no = hn::Set(d, static_cast<double>(j));
      if (live_a) live_a = Step(d, b, a, h, hh, h6, two, step_no);
      if (live_c) live_c = Step(d, b, c, h, hh, h6, two, step_no);
    }
    StoreVector(d, a, b);
    StoreVector(d, c, b);
  }
  if (i < vectors) {
    LaneVector a = LoadVector(d, b, i * n);
    bool live = !hn::AllFalse(d, hn::Eq(a.ended, hn::Zero(d)));
    for (std::size_t j = 1; j <= b.steps && live; ++j) {
      live = Step(d, b, a, h, hh, h6, two, hn::Set(d, static_cast<double>(j)));
    }
    StoreVector(d, a, b);
  }
}

std::size_t VectorWidth() {
  return hn::Lanes(D());
}

}  // namespace HWY_NAMESPACE
}  // namespace ehatune::detail
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include <hwy/targets.h>

namespace ehatune::detail {

HWY_EXPORT(AdvanceLanes);
HWY_EXPORT(VectorWidth);

void advance_lanes(LaneBlock& block) {
  HWY_DYNAMIC_DISPATCH(AdvanceLanes)(block);
}

std::size_t lane_vector_width() {
  return HWY_DYNAMIC_DISPATCH(VectorWidth)();
}

std::vector<std::int64_t> compiled_lane_targets() {
  // Lowest bit first, which is the best target on x86; affected by set_lane_target().
  return hwy::SupportedAndGeneratedTargets();
}

std::string lane_target_label(std::int64_t target) {
  return hwy::TargetName(target);
}

std::string dispatched_lane_target() {
  // The chosen target is the best of the supported ones that were compiled.
  const std::int64_t supported = hwy::SupportedTargets() & HWY_TARGETS;
  return hwy::TargetName(supported & -supported);
}

void set_lane_target(std::int64_t target) {
  hwy::SetSupportedTargetsForTest(target);
  hwy::GetChosenTarget().Update(hwy::SupportedTargets());
}

}  // namespace ehatune::detail
#endif  // HWY_ONCE
