#include "brace/clicks.hpp"

#include <lcm/lcm-cpp.hpp>

namespace brace::vision {

Expected<std::shared_ptr<ClickPublisher>> ClickPublisher::open(const std::string &url, const std::string &channel) {
    using R = Expected<std::shared_ptr<ClickPublisher>>;
    std::shared_ptr<ClickPublisher> p(new ClickPublisher());
    p->lcm_ = std::make_unique<lcm::LCM>(url);
    p->channel_ = channel;
    if (!p->lcm_->good()) {
        return R::fail("cannot start LCM" + (url.empty() ? std::string() : " on " + url) +
                       " (no multicast route?); check the network or pass --lcm-url");
    }
    return R::ok(p);
}

std::string ClickPublisher::publish(const brace::click_t &click) {
    if (lcm_->publish(channel_, &click) != 0)
        return "cannot publish on LCM channel " + channel_;
    return "";
}

ClickPublisher::~ClickPublisher() = default;

} // namespace brace::vision
