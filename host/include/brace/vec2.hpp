// Small plane-geometry helpers shared by calibration and the assembly geometry.
#pragma once

#include <Eigen/Core>

namespace brace {

// z of the 3D cross product of two plane vectors: twice the signed area of the triangle (0, a, b).
inline double cross(const Eigen::Vector2d &a, const Eigen::Vector2d &b) {
    return a.x() * b.y() - a.y() * b.x();
}

} // namespace brace
