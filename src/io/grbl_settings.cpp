#include "cdpr/io/grbl_settings.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>

namespace cdpr::io {

namespace {

std::string setting_name(int n) {
  if (n == 376) return "rotary axes mask";
  const int group = n / 10;
  const int axis = n % 10;
  const char* what = group == 10   ? " steps/mm"
                     : group == 11 ? " max rate mm/min"
                     : group == 12 ? " acceleration mm/s^2"
                     : group == 13 ? " max travel mm"
                                   : nullptr;
  if (!what) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "$%d", n);
    return buf;
  }
  // Built with append (not operator+): GCC 12 warns falsely (-Wrestrict) on the concatenation.
  std::string name;
  const auto letter = static_cast<std::size_t>(axis);
  name.push_back(letter < kGrblAxisLetters.size() ? kGrblAxisLetters[letter] : '?');
  name.append(what);
  return name;
}
}  // namespace

std::map<int, double> expected_grbl_settings(const RobotModel& model, const BoardConfig& board, bool grblhal) {
  std::map<int, double> out;
  for (int i = 0; i < kCables; ++i) {
    const int found = grbl_axis_index(board.axis_letters[static_cast<std::size_t>(i)]);
    const int axis = found >= 0 ? found : i;
    out[100 + axis] = model.steps_per_mm(i);
    out[110 + axis] = board.max_rate_mm_min[static_cast<std::size_t>(i)];
    out[120 + axis] = board.acceleration_mm_s2[static_cast<std::size_t>(i)];
    out[130 + axis] = model.robot().cable_max_mm - model.robot().cable_min_mm;
  }
  if (grblhal) out[376] = 0;
  return out;
}

std::vector<GrblSettingCheck> check_grbl_settings(const std::map<int, double>& expected,
                                                  const std::map<int, double>& actual) {
  std::vector<GrblSettingCheck> out;
  for (const auto& [n, v] : expected) {
    GrblSettingCheck c;
    c.number = n;
    c.name = setting_name(n);
    c.expected = v;
    if (auto it = actual.find(n); it != actual.end()) {
      c.actual = it->second;
      // The board prints 3 decimals (and stores a float): equal to within the printed precision.
      const double tol = 0.0005 + 1e-6 * std::abs(v);
      c.matches = std::abs(it->second - v) <= tol;
    } else {
      // A board without $376 (classic grbl) has no rotary axes: nothing to fix.
      c.matches = n == 376;
    }
    out.push_back(c);
  }
  return out;
}

std::string format_grbl_setting(int number, double value) {
  char buf[64];
  if (number >= 100 && number < 110) {
    std::snprintf(buf, sizeof buf, "$%d=%.4f", number, value);
  } else if (number == 376 || number < 100) {
    std::snprintf(buf, sizeof buf, "$%d=%d", number, static_cast<int>(std::lround(value)));
  } else {
    std::snprintf(buf, sizeof buf, "$%d=%.3f", number, value);
  }
  return buf;
}

}  // namespace cdpr::io
