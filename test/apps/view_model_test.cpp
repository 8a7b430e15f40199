// What `cdpr view` draws (apps/cdpr/view_model.hpp): the image paired with the detection of its
// own frame, the world -> image similarity through the fixed landmarks, the plan at the frame's
// capture time, and the path error as the distance to the planned path.
#include <gtest/gtest.h>

#include "view_model.hpp"

namespace cdpr::cli {
namespace {

cdpr::landmark_t square(const std::string& name, double cx, double cy, double half) {
  cdpr::landmark_t l{};
  l.name = name;
  l.size_mm = 80;
  l.center_px[0] = cx;
  l.center_px[1] = cy;
  const double d[4][2] = {{-half, -half}, {half, -half}, {half, half}, {-half, half}};
  for (int k = 0; k < 4; ++k) {
    l.corners_px[k][0] = cx + d[k][0];
    l.corners_px[k][1] = cy + d[k][1];
  }
  return l;
}

// Pulleys at world (0, 0) and (940, 0) mm seen at (500, 100) and (1440, 100) px: 1 px per mm.
cdpr::landmarks_t detection(std::int64_t seq, std::int64_t frame_utime, double x_mm, double y_mm) {
  cdpr::landmarks_t m{};
  m.frame_sequence = seq;
  m.frame_utime = frame_utime;
  m.mode = "track";
  m.landmarks = {square("pulley_ul", 500, 100, 40), square("pulley_ur", 1440, 100, 40),
                 square("effector", 500 + x_mm, 100 + y_mm, 55)};
  m.count = 3;
  m.effector_valid = true;
  m.effector = {x_mm, y_mm};
  m.effector_center_px[0] = 500 + x_mm;
  m.effector_center_px[1] = 100 + y_mm;
  return m;
}

std::vector<FixedLandmarkConfig> fixed() {
  return {{"pulley_ul", 80, Eigen::Vector2d(0, 0)}, {"pulley_ur", 80, Eigen::Vector2d(940, 0)}};
}

cdpr::state_t state(std::int64_t utime, double planned_x_mm, double planned_y_mm) {
  cdpr::state_t s{};
  s.utime = utime;
  s.instance_id = 7;
  s.mode = "moving";
  s.planned = {planned_x_mm, planned_y_mm};
  s.correction = {0.25, -0.5};
  return s;
}

TEST(ViewModel, TheSimilarityThroughTheFixedLandmarksMapsWorldToImage) {
  const auto map = ViewModel::world_to_image(detection(1, 0, 470, 450), fixed());
  ASSERT_TRUE(map);
  EXPECT_NEAR((*map)["a"][0].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR((*map)["a"][1].get<double>(), 0.0, 1e-12);
  EXPECT_NEAR((*map)["t"][0].get<double>(), 500.0, 1e-9);
  EXPECT_NEAR((*map)["t"][1].get<double>(), 100.0, 1e-9);
  cdpr::landmarks_t one = detection(1, 0, 470, 450);
  one.landmarks.erase(one.landmarks.begin());  // one fixed landmark: no map
  EXPECT_FALSE(ViewModel::world_to_image(one, fixed()));
}

TEST(ViewModel, AnImageIsPairedWithItsOwnFramesDetectionAndThePlanAtThatTime) {
  ViewModel v(fixed(), false);
  // The plan moves 1 mm per 10 ms along x; the frame of 1.015 s sees the effector at x 471.
  for (int k = 0; k <= 10; ++k) v.on_state(state(1'000'000 + k * 10'000, 470.0 + k, 450.0), 0.0);
  v.on_landmarks(detection(41, 1'015'000, 471.0, 450.0));
  v.on_landmarks(detection(42, 1'080'000, 480.0, 450.0));
  cdpr::image_t im{};
  im.frame_sequence = 41;
  im.frame_utime = 1'015'000;
  im.step = 3;
  im.jpeg = {1, 2, 3};
  im.size = 3;
  v.on_image(im);
  const nlohmann::json j = v.snapshot(0.0, 0);
  ASSERT_FALSE(j["image"].is_null());
  EXPECT_EQ(j["image"]["detection"]["frame_sequence"], 41);  // not the newer detection of 42
  EXPECT_NEAR(j["image"]["planned_mm"][0].get<double>(), 471.5, 1e-9);
  ASSERT_EQ(j["plot"].size(), 2u);
  // On the planned line (y 450, x 470-480): no path error, however far behind the plan.
  EXPECT_NEAR(j["plot"][0][1].get<double>(), 0.0, 1e-9);
  EXPECT_NEAR(j["plot"][1][1].get<double>(), 0.0, 1e-9);
  EXPECT_NEAR(j["plot"][0][2].get<double>(), 0.25, 1e-12);  // the correction then
  EXPECT_EQ(v.snapshot(0.0, 2)["plot"].size(), 0u);                 // nothing new after 2
  EXPECT_EQ(v.jpeg(41)->size(), 3u);
  EXPECT_FALSE(v.jpeg(42));
}

TEST(ViewModel, ThePathErrorIsTheDistanceToThePlannedPolyline) {
  std::deque<cdpr::state_t> plan;
  EXPECT_FALSE(ViewModel::distance_to_plan(plan, {0, 0}));
  plan.push_back(state(0, 0, 0));
  EXPECT_NEAR(*ViewModel::distance_to_plan(plan, {3, 4}), 5.0, 1e-12);  // at rest: to the pose
  plan.push_back(state(10, 10, 0));
  plan.push_back(state(20, 10, 10));
  EXPECT_NEAR(*ViewModel::distance_to_plan(plan, {5, -2}), 2.0, 1e-12);   // across the first leg
  EXPECT_NEAR(*ViewModel::distance_to_plan(plan, {12.5, 6}), 2.5, 1e-12); // across the second
  EXPECT_NEAR(*ViewModel::distance_to_plan(plan, {13, 14}), 5.0, 1e-12);  // past the end
}

}  // namespace
}  // namespace cdpr::cli
