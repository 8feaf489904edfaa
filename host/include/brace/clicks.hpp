// Publishing clicked image points to LCM (channel BRACE_CLICKS, type brace::click_t): the camera
// viewer's output, read by calibration, pairing and labelling tools.
#pragma once

#include <memory>
#include <string>

#include "brace/click_t.hpp"
#include "brace/expected.hpp"

namespace lcm {
class LCM;
}

namespace brace::vision {

inline constexpr const char *kClickChannel = "BRACE_CLICKS";

class ClickPublisher {
public:
    // url: an LCM provider URL ("" = LCM's default, or $LCM_DEFAULT_URL). Fails when LCM cannot start.
    static Expected<std::shared_ptr<ClickPublisher>> open(const std::string &url,
                                                          const std::string &channel = kClickChannel);
    // Publishes one click; "" on success, else the reason.
    std::string publish(const brace::click_t &click);
    ~ClickPublisher();

private:
    ClickPublisher() = default;
    std::unique_ptr<lcm::LCM> lcm_;
    std::string channel_;
};

} // namespace brace::vision
