// brace calib capture (calibration by touching marks with the fingertip): the command, and its
// window, where each click takes the fingertip's reading (see calib_capture.cpp).
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "arm_watch.hpp"
#include "brace/calib.hpp"

namespace brace::cli {

int calib_capture(const std::vector<std::string> &args);

// A click at `px` takes the fingertip's reading as a new mark: "" when taken, else why not (no
// reading now, or the fingertip still on a mark taken before).
std::string take_mark(std::vector<calib::PointPair> &marks, const Eigen::Vector2d &px, const ArmWatch &w);

// The window over `image` until Enter with marks that calibrate; a refused click or Enter says why on
// screen and on stderr. Throws "calibration capture cancelled; nothing written" on q / Esc.
std::vector<calib::PointPair> capture_window(const cv::Mat &image, ArmWatch &w);

} // namespace brace::cli
