#include "classify.hpp"

#include <cmath>

namespace cdpr::vision::detail {

namespace {
constexpr double kSizeTolerance = 0.25;      // relative, covers tilt and parallax
constexpr double kPositionTolerance = 0.15;  // of the first two landmarks' image distance
constexpr double kMaxRollRad = 0.6;
// Scratch for one hypothesis, on the stack for the usual small layouts.
constexpr int kMaxFixed = 16;

bool size_fits(double side_px, double expected_px) {
  return std::abs(side_px - expected_px) <= kSizeTolerance * expected_px;
}

// One fixed landmark: the pair whose size ratio fits best (effector / fixed).
void classify_single_fixed(const std::vector<SquareFit>& cands, const VisionConfig& cfg, Assignment& out) {
  const int nc = static_cast<int>(cands.size());
  const double want = cfg.effector_size_mm / cfg.fixed_landmarks[0].size_mm;
  double best = kSizeTolerance;
  for (int f = 0; f < nc; ++f) {
    for (int e = 0; e < nc; ++e) {
      if (e == f) continue;
      const double err = std::abs(cands[static_cast<std::size_t>(e)].side_px / cands[static_cast<std::size_t>(f)].side_px / want - 1);
      if (err < best) {
        best = err;
        out.fixed[0] = f;
        out.effector = e;
      }
    }
  }
  if (out.fixed[0] < 0 && nc >= 1) out.fixed[0] = 0;
}

// The layout as the hypothesis "candidates a and b are fixed landmarks 0 and 1" maps it into the
// image: a similarity (scale s px per mm, roll) about landmark a.
struct LayoutMap {
  Point2 origin_px;     // landmark 0's centre (candidate a)
  Eigen::Vector2d origin_mm;
  double cr = 0, sr = 0;  // s cos(roll), s sin(roll)
  double s = 0;           // px per mm
  double id = 0;          // image distance of a and b, px
  Point2 predict(double x, double y) const {
    const double dx = x - origin_mm.x(), dy = y - origin_mm.y();
    return Point2{origin_px.x + cr * dx - sr * dy, origin_px.y + sr * dx + cr * dy};
  }
};

// The map of the pair (a, b), false if their sizes or roll do not fit the layout.
bool pair_map(const SquareFit& A, const SquareFit& B, const VisionConfig& cfg, LayoutMap& m) {
  const auto& f0 = cfg.fixed_landmarks[0];
  const auto& f1 = cfg.fixed_landmarks[1];
  const double wdx = f1.center_mm.x() - f0.center_mm.x(), wdy = f1.center_mm.y() - f0.center_mm.y();
  const double wd = std::hypot(wdx, wdy);
  const double idx = B.center_ideal.x - A.center_ideal.x, idy = B.center_ideal.y - A.center_ideal.y;
  m.id = std::hypot(idx, idy);
  m.s = m.id / wd;
  if (!size_fits(A.side_px, m.s * f0.size_mm) || !size_fits(B.side_px, m.s * f1.size_mm)) return false;
  const double roll = std::atan2(idy, idx) - std::atan2(wdy, wdx);
  const double roll_w = std::remainder(roll, 2 * 3.141592653589793);
  if (std::abs(roll_w) > kMaxRollRad) return false;
  m.cr = std::cos(roll_w) * m.s;
  m.sr = std::sin(roll_w) * m.s;
  m.origin_px = A.center_ideal;
  m.origin_mm = f0.center_mm;
  return true;
}

// Fixed landmarks 2.. of a hypothesis: each the unused candidate nearest its predicted place
// (within kPositionTolerance of the pair's distance, of a fitting size). Adds 1 to score per
// landmark found and its relative distance to err_sum.
void match_other_fixed(const std::vector<SquareFit>& cands, const VisionConfig& cfg, const LayoutMap& m, int* hyp,
                       double& score, double& err_sum) {
  const int nf = static_cast<int>(cfg.fixed_landmarks.size());
  const int nc = static_cast<int>(cands.size());
  const int a = hyp[0], b = hyp[1];
  for (int i = 2; i < nf && i < kMaxFixed; ++i) {
    const auto& fi = cfg.fixed_landmarks[static_cast<std::size_t>(i)];
    const Point2 p = m.predict(fi.center_mm.x(), fi.center_mm.y());
    double best_d = kPositionTolerance * m.id;
    for (int c = 0; c < nc; ++c) {
      if (c == a || c == b) continue;
      bool used = false;
      for (int j = 2; j < i; ++j) used = used || hyp[j] == c;
      if (used) continue;
      const SquareFit& C = cands[static_cast<std::size_t>(c)];
      const double d = std::hypot(C.center_ideal.x - p.x, C.center_ideal.y - p.y);
      if (d < best_d && size_fits(C.side_px, m.s * fi.size_mm)) {
        best_d = d;
        hyp[i] = c;
      }
    }
    if (hyp[i] >= 0) {
      score += 1;
      err_sum += best_d / m.id;
    }
  }
}

// Effector: the best size match among the squares no fixed landmark took (-1 if none fits);
// eff_err its relative size error.
int match_effector(const std::vector<SquareFit>& cands, const VisionConfig& cfg, double s, const int* hyp,
                   double& eff_err) {
  const int nf = static_cast<int>(cfg.fixed_landmarks.size());
  const int nc = static_cast<int>(cands.size());
  int eff = -1;
  eff_err = kSizeTolerance;
  for (int c = 0; c < nc; ++c) {
    bool used = false;
    for (int j = 0; j < nf && j < kMaxFixed; ++j) used = used || hyp[j] == c;
    if (used) continue;
    const double want = s * cfg.effector_size_mm;
    const double err = std::abs(cands[static_cast<std::size_t>(c)].side_px - want) / want;
    if (err < eff_err) {
      eff_err = err;
      eff = c;
    }
  }
  return eff;
}
}  // namespace

void classify(const std::vector<SquareFit>& cands, const VisionConfig& cfg, Assignment& out) {
  const int nf = static_cast<int>(cfg.fixed_landmarks.size());
  const int nc = static_cast<int>(cands.size());
  out.fixed.assign(static_cast<std::size_t>(nf), -1);
  out.effector = -1;
  if (nc == 0) return;
  if (nf == 1) {
    classify_single_fixed(cands, cfg, out);
    return;
  }
  // Every ordered pair as fixed landmarks 0 and 1; the hypothesis explaining most landmarks
  // (closest to their predicted places, effector closest to its size) wins.
  double best_score = -1;
  int hyp[kMaxFixed];
  for (int a = 0; a < nc; ++a) {
    for (int b = 0; b < nc; ++b) {
      if (a == b) continue;
      LayoutMap m;
      if (!pair_map(cands[static_cast<std::size_t>(a)], cands[static_cast<std::size_t>(b)], cfg, m)) continue;
      double score = 2;
      double err_sum = 0;
      for (int i = 0; i < nf && i < kMaxFixed; ++i) hyp[i] = -1;
      hyp[0] = a;
      hyp[1] = b;
      match_other_fixed(cands, cfg, m, hyp, score, err_sum);
      double eff_err;
      const int eff = match_effector(cands, cfg, m.s, hyp, eff_err);
      if (eff >= 0) score += 1;
      score -= 0.5 * err_sum + 0.1 * eff_err;
      if (score > best_score) {
        best_score = score;
        for (int i = 0; i < nf && i < kMaxFixed; ++i) out.fixed[static_cast<std::size_t>(i)] = hyp[i];
        out.effector = eff;
      }
    }
  }
}

}  // namespace cdpr::vision::detail
