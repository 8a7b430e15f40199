// The number of cables (and motors, drums, anchors) of the robot: a planar robot with four.
// Every array indexed by cable has this size; its own header so that interfaces that only size
// arrays (the motion link, the board options) need nothing else of the robot.
#pragma once

namespace cdpr {

inline constexpr int kCables = 4;

}  // namespace cdpr
