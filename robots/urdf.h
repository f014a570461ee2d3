// URDF loader (tinyxml2): reads a robot into a RobotDescription (robots/robot_model.h).
//
// Supported: <link> with <inertial> (origin xyz/rpy, mass, the six inertia entries; a rotated
// inertial frame is turned into link axes) and <collision> box / cylinder / sphere with an
// origin; <joint> of type revolute (origin, axis, <limit lower upper effort velocity>) and fixed
// (merged into the parent when the model is built). Ignored: <visual> (meshes need not exist),
// <material>, <transmission>, <gazebo> and any tag the loader does not know (e.g. Onshape's
// <joint_properties>). Links and joints may come in any order.
// URDF defaults apply: missing <origin> = identity, missing <axis> = (1, 0, 0), missing
// <inertial> = massless link; lower/upper default to 0.
//
// Errors are std::invalid_argument naming the source, the line and the element:
//   robot.urdf:12: <joint name="j1"> <limit>: attribute 'effort' is missing
//   robot.urdf:12: <joint name="j1">: unsupported joint type 'prismatic' (supported: revolute,
//   fixed) robot.urdf:7: malformed XML (XML_ERROR_MISMATCHED_ELEMENT)
// Tree errors (unknown parent, two roots, cycles) come from check_robot_description() with the
// same "file:line: <element>" prefix.
#pragma once

#include <string>
#include <string_view>

#include "robots/robot_model.h"

namespace curricullm {

// Parses URDF text; `source_name` (e.g. the file name) prefixes every error message.
RobotDescription parse_urdf(std::string_view xml, const std::string& source_name);
// Reads and parses a file (read errors name the file; parse errors name the file as given).
RobotDescription load_urdf(const std::string& path);

}  // namespace curricullm
