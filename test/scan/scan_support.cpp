#include "scan_support.hpp"

#include <algorithm>
#include <numbers>

namespace cdpr::scan::test {

std::vector<double> column_truth(const sim::ScanFrame& f, std::vector<double>* slope_deg) {
  std::vector<double> y(static_cast<std::size_t>(f.width), std::nan(""));
  std::vector<int> hits(static_cast<std::size_t>(f.width), 0);
  if (slope_deg) slope_deg->assign(static_cast<std::size_t>(f.width), std::nan(""));
  for (const auto& run : f.runs) {
    for (std::size_t i = 0; i + 1 < run.size(); ++i) {
      const auto& a = run[i].px;
      const auto& b = run[i + 1].px;
      const double lo = std::min(a.x(), b.x()), hi = std::max(a.x(), b.x());
      for (int x = static_cast<int>(std::ceil(lo)); x <= static_cast<int>(std::floor(hi)) && x < f.width; ++x) {
        if (x < 0 || (x == hi && hi != lo && x != lo)) continue;  // a shared vertex counts once
        const double t = hi == lo ? 0.0 : (x - a.x()) / (b.x() - a.x());
        y[static_cast<std::size_t>(x)] = a.y() + t * (b.y() - a.y());
        ++hits[static_cast<std::size_t>(x)];
        if (slope_deg) {
          (*slope_deg)[static_cast<std::size_t>(x)] =
              std::atan(std::abs((b.y() - a.y()) / (b.x() - a.x()))) * 180.0 / std::numbers::pi;
        }
      }
    }
  }
  for (std::size_t x = 0; x < y.size(); ++x) {
    if (hits[x] != 1) y[x] = std::nan("");
  }
  return y;
}

ErrorStats stats(const std::vector<double>& e) {
  ErrorStats s;
  double sum = 0, sq = 0;
  for (double v : e) {
    sum += v;
    sq += v * v;
    s.max_abs = std::max(s.max_abs, std::abs(v));
  }
  s.n = static_cast<int>(e.size());
  if (s.n > 0) {
    s.bias = sum / s.n;
    s.rms = std::sqrt(sq / s.n);
  }
  return s;
}

}  // namespace cdpr::scan::test
