#include "options.hpp"

#include <cctype>
#include <cmath>
#include <cstdlib>

#include "command.hpp"

namespace brace::cli {

Options::Options(const std::vector<std::string> &args, const std::set<std::string> &valued,
                 const std::set<std::string> &flags, const std::map<std::string, std::string> &aliases) {
    for (std::size_t i = 0; i < args.size(); ++i) {
        std::string a = args[i];
        const bool looks_numeric =
            a.size() > 1 && a[0] == '-' && (std::isdigit(static_cast<unsigned char>(a[1])) || a[1] == '.');
        if (a.empty() || a[0] != '-' || a == "-" || looks_numeric) {
            positional_.push_back(a);
            continue;
        }
        if (a == "--help" || a == "-h") {
            help_ = true;
            continue;
        }
        std::optional<std::string> inline_value;
        if (const auto eq = a.find('='); a.rfind("--", 0) == 0 && eq != std::string::npos) {
            inline_value = a.substr(eq + 1);
            a = a.substr(0, eq);
        }
        if (const auto al = aliases.find(a); al != aliases.end())
            a = al->second;
        if (flags.count(a) != 0) {
            if (inline_value)
                throw UsageError("option " + a + " takes no value");
            flags_.insert(a);
        } else if (valued.count(a) != 0) {
            if (!inline_value) {
                if (i + 1 >= args.size())
                    throw UsageError("option " + a + " needs a value");
                inline_value = args[++i];
            }
            values_.emplace(a, *inline_value);
        } else {
            throw UsageError("unknown option " + a);
        }
    }
}

std::optional<std::string> Options::get(const std::string &name) const {
    const auto r = values_.equal_range(name);
    if (r.first == r.second)
        return std::nullopt;
    return std::prev(r.second)->second;
}

std::vector<std::string> Options::all(const std::string &name) const {
    std::vector<std::string> out;
    const auto r = values_.equal_range(name);
    for (auto it = r.first; it != r.second; ++it)
        out.push_back(it->second);
    return out;
}

std::string Options::required(const std::string &name) const {
    auto v = get(name);
    if (!v)
        throw UsageError("missing required option " + name);
    return *v;
}

double Options::parse_number(const std::string &what, const std::string &text) {
    char *end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || end == nullptr || *end != '\0' || !std::isfinite(v)) {
        throw UsageError(what + " '" + text + "' is not a number");
    }
    return v;
}

std::vector<double> Options::parse_list(const std::string &what, const std::string &text, std::size_t n,
                                        const std::string &form) {
    std::vector<double> v;
    for (std::size_t start = 0;;) {
        const auto comma = text.find(',', start);
        v.push_back(
            parse_number(what, text.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
        if (comma == std::string::npos)
            break;
        start = comma + 1;
    }
    if (v.size() != n)
        throw UsageError(what + " '" + text + "' is not " + form);
    return v;
}

std::pair<double, double> Options::parse_pair(const std::string &what, const std::string &text) {
    const auto v = parse_list(what, text, 2, "two numbers A,B");
    return {v[0], v[1]};
}

std::optional<double> Options::number(const std::string &name) const {
    auto v = get(name);
    if (!v)
        return std::nullopt;
    return parse_number(name, *v);
}

std::optional<long> Options::integer(const std::string &name) const {
    auto v = get(name);
    if (!v)
        return std::nullopt;
    char *end = nullptr;
    const long x = std::strtol(v->c_str(), &end, 10);
    if (v->empty() || *end != '\0')
        throw UsageError(name + " '" + *v + "' is not an integer");
    return x;
}

} // namespace brace::cli
