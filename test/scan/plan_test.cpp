// PLAN.csv with and without the axis-shift columns a robot scan writes.
#include "cdpr/scan/plan.hpp"

#include <gtest/gtest.h>

namespace cdpr::scan {
namespace {

TEST(ScanPlan, ShiftColumnsRoundTripAndPlainPlansStayPlain) {
  const std::vector<PlanEntry> plain = regular_plan(2, 2, 3.0, 1.5);
  EXPECT_EQ(format_plan_csv(plain).substr(0, 26), "image,offset_mm,angle_deg\n");
  std::vector<PlanEntry> shifted = plain;
  shifted[1].shift_x_mm = -0.0413;
  shifted[2].shift_y_mm = 0.027;
  const std::string text = format_plan_csv(shifted);
  EXPECT_EQ(text.substr(0, text.find('\n')), "image,offset_mm,angle_deg,shift_x_mm,shift_y_mm");
  auto back = parse_plan_csv(text);
  ASSERT_TRUE(back.has_value()) << back.error().message;
  ASSERT_EQ(back->size(), shifted.size());
  for (std::size_t i = 0; i < shifted.size(); ++i) {
    EXPECT_EQ((*back)[i].image, shifted[i].image);
    EXPECT_DOUBLE_EQ((*back)[i].offset_mm, shifted[i].offset_mm);
    EXPECT_NEAR((*back)[i].shift_x_mm, shifted[i].shift_x_mm, 1e-9);
    EXPECT_NEAR((*back)[i].shift_y_mm, shifted[i].shift_y_mm, 1e-9);
  }
  auto bad = parse_plan_csv("image,offset_mm,angle_deg,shift_x_mm,shift_y_mm\na.png,3,0,0.1\n");
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("line 2"), std::string::npos) << bad.error().message;
}

}  // namespace
}  // namespace cdpr::scan
