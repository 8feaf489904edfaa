// Numbers as the vision modules' messages print them.
#pragma once

#include <cstdio>
#include <opencv2/core.hpp>
#include <string>

namespace brace::vision {

// "WxH".
inline std::string size_text(cv::Size s) {
    return std::to_string(s.width) + "x" + std::to_string(s.height);
}

// v with `digits` decimals.
inline std::string fixed(double v, int digits) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.*f", digits, v);
    return buf;
}

} // namespace brace::vision
