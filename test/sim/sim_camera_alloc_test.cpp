// SimCamera does not allocate per frame once warmed (create() renders the first frame): global
// operator new is replaced in this test binary and counts while a test holds the gate open.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <vector>

#include "cdpr/sim/scene_frameset.hpp"
#include "alloc_counter.hpp"
#include "cdpr/sim/sim_camera.hpp"


namespace cdpr::sim {
namespace {

long allocations_per_12_frames(const std::string& scene) {
  auto spec = category_spec(scene, 0);
  if (!spec) return -1;
  auto cam = SimCamera::create(*spec);
  if (!cam) return -1;
  std::vector<std::uint8_t> jpeg;
  if (!(*cam)->render_jpeg({470, 450}, jpeg)) return -1;  // sizes `jpeg`
  long allocations = 0;
  {
    const test::AllocationGate gate;
    for (int i = 0; i < 12; ++i) {
      const double a = 0.5 * i;
      if (!(*cam)->render_jpeg({470 + 60 * std::cos(a), 450 + 60 * std::sin(a)}, jpeg)) break;
    }
    allocations = gate.count();
  }
  if ((*cam)->frames() != 13u) return -1;
  return allocations;
}

TEST(SimCameraAllocation, NoHeapAllocationPerFrameOnceWarm) {
  for (const char* scene : {"clean", "noisy", "distortion", "tilt"}) EXPECT_EQ(allocations_per_12_frames(scene), 0) << scene;
}

}  // namespace
}  // namespace cdpr::sim
