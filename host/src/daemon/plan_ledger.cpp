// Plan ids already accepted: a repeated id is acknowledged as DUPLICATE, never executed again, also
// after a daemon restart when the ledger lives in a file.
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "brace/atomic_file.hpp"
#include "brace/daemon.hpp"

namespace brace::daemon {
namespace {

const char *const kHeader = "brace plan ledger v1";

bool parse_id(const std::string &line, int64_t *out) {
    if (line.empty() || line.size() > 20)
        return false;
    errno = 0;
    char *end = nullptr;
    const long long v = std::strtoll(line.c_str(), &end, 10);
    if (errno != 0 || *end != '\0')
        return false;
    *out = static_cast<int64_t>(v);
    return true;
}

} // namespace

void PlanLedger::remember(int64_t plan_id) {
    if (!ids_.insert(plan_id).second)
        return;
    order_.push_back(plan_id);
    while (order_.size() > capacity_) {
        ids_.erase(order_.front());
        order_.pop_front();
    }
}

bool PlanLedger::open(const std::string &path, std::string *error) {
    path_ = path;
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        if (errno != ENOENT) {
            *error = "cannot read the plan ledger " + path + " (" + std::strerror(errno) + "); fix its permissions";
            return false;
        }
        return rewrite(error); // a new ledger: header only
    }
    std::stringstream ss;
    ss << in.rdbuf();
    std::string text = ss.str();
    // A last line without its newline was being appended when power was lost: its plan was never
    // acknowledged as accepted, so the id is not one that ran. Dropped, and the file rewritten.
    const bool torn_tail = !text.empty() && text.back() != '\n';
    if (torn_tail)
        text.erase(text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1);
    std::istringstream lines(text);
    std::string line;
    if (!std::getline(lines, line) || line != kHeader) {
        *error =
            "plan ledger " + path + " does not start with '" + kHeader + "' (not a ledger, or corrupt); move it away";
        return false;
    }
    size_t number = 1;
    while (std::getline(lines, line)) {
        ++number;
        int64_t id = 0;
        if (!parse_id(line, &id)) {
            *error = "plan ledger " + path + " line " + std::to_string(number) + " '" + line.substr(0, 40) +
                     "' is not a plan id (corrupt file); move it away (braced then forgets which plans ran)";
            return false;
        }
        remember(id);
        ++lines_;
    }
    return torn_tail ? rewrite(error) : true;
}

bool PlanLedger::rewrite(std::string *error) {
    std::string text = std::string(kHeader) + "\n";
    for (const int64_t id : order_)
        text += std::to_string(id) + "\n";
    try {
        calib::write_file_atomic(path_, text);
    } catch (const std::exception &e) {
        *error = std::string("cannot write the plan ledger: ") + e.what();
        return false;
    }
    lines_ = order_.size();
    return true;
}

bool PlanLedger::record(int64_t plan_id, std::string *error) {
    std::string ignored;
    if (error == nullptr)
        error = &ignored;
    if (path_.empty() || ids_.count(plan_id) != 0) {
        remember(plan_id);
        return true;
    }
    const int fd = ::open(path_.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
    if (fd < 0) {
        *error = "cannot append to the plan ledger " + path_ + " (" + std::strerror(errno) + ")";
        return false;
    }
    const std::string line = std::to_string(plan_id) + "\n";
    const bool ok = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size()) && ::fsync(fd) == 0;
    const int saved = errno;
    ::close(fd);
    if (!ok) {
        *error = "cannot append to the plan ledger " + path_ + " (" + std::strerror(saved) + ")";
        return false;
    }
    remember(plan_id);
    ++lines_;
    return lines_ <= 2 * capacity_ || rewrite(error);
}

} // namespace brace::daemon
