// The Berkeley Humanoid as the project's own built-in robot description.
//
// Written in C++ from the numbers of ../shared/reference/berkeley_humanoid_facts.md (sections
// 2-5: links with mass, COM and full inertia; box and cylinder collisions; the 12 revolute joints
// with origins, axes and limits; the two massless foot frames on fixed joints, which RobotModel
// merges away). Numbers are the facts' rounded ones (COM 1e-6 m, inertia 5 significant digits);
// angles that are exact multiples of 5 degrees are written as such. Total mass 16.0568 kg. No
// file from the description package is used or needed at run time.
//
// Declaration order is the tree order (left leg before right leg), so RobotModel's breadth-first
// order interleaves the legs: LL_HR, LR_HR, LL_HAA, LR_HAA, ..., LL_FAA, LR_FAA.
#pragma once

#include "robots/robot_model.h"

namespace curricullm {

RobotDescription berkeley_humanoid_description();

}  // namespace curricullm
