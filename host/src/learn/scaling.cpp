// Feature scaling with svm-scale's semantics and range-file format.
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "brace/learn.hpp"

namespace brace::learn {

Scaling Scaling::fit(const Dataset &d, double lower, double upper) {
    Scaling s;
    s.lower = lower;
    s.upper = upper;
    const auto dim = static_cast<std::size_t>(d.dim());
    s.min.assign(dim, std::numeric_limits<double>::infinity());
    s.max.assign(dim, -std::numeric_limits<double>::infinity());
    for (const auto &row : d.x) {
        for (std::size_t i = 0; i < dim; ++i) {
            const double v = i < row.size() ? row[i] : 0.0; // absent = 0, as svm-scale counts it
            s.min[i] = std::min(s.min[i], v);
            s.max[i] = std::max(s.max[i], v);
        }
    }
    return s;
}

double Scaling::apply(int i, double v) const {
    const auto k = static_cast<std::size_t>(i);
    if (k >= min.size() || min[k] == max[k])
        return 0.0;
    if (v == min[k])
        return lower;
    if (v == max[k])
        return upper;
    return lower + (upper - lower) * (v - min[k]) / (max[k] - min[k]);
}

std::vector<double> Scaling::apply(const std::vector<double> &x) const {
    std::vector<double> out(min.size(), 0.0);
    for (std::size_t i = 0; i < out.size(); ++i)
        out[i] = apply(static_cast<int>(i), i < x.size() ? x[i] : 0.0);
    return out;
}

Dataset Scaling::apply(const Dataset &d) const {
    Dataset out;
    out.y = d.y;
    out.x.reserve(d.size());
    for (const auto &r : d.x)
        out.x.push_back(apply(r));
    return out;
}

std::string Scaling::to_range_text() const {
    std::string out = "x\n";
    char buf[128];
    std::snprintf(buf, sizeof buf, "%.17g %.17g\n", lower, upper);
    out += buf;
    for (std::size_t i = 0; i < min.size(); ++i) {
        if (min[i] == max[i])
            continue;
        std::snprintf(buf, sizeof buf, "%zu %.17g %.17g\n", i + 1, min[i], max[i]);
        out += buf;
    }
    return out;
}

Expected<Scaling> Scaling::parse_range(const std::string &text, const std::string &what) {
    std::istringstream in(text);
    std::string tag;
    if (!(in >> tag) || tag != "x") {
        return Expected<Scaling>::fail(what + ": not an svm-scale range file (first line is not 'x')");
    }
    Scaling s;
    if (!(in >> s.lower >> s.upper) || !(s.lower < s.upper)) {
        return Expected<Scaling>::fail(what + ": bad '<lower> <upper>' line");
    }
    // One '<index> <min> <max>' per line: a line cut short (a truncated file) is refused, not read as
    // the features before it (the rest would be silently unscaled).
    std::string line;
    while (std::getline(in, line)) {
        std::istringstream fields(line);
        long idx;
        double lo, hi;
        std::string extra;
        if (!(fields >> idx)) {
            if (fields.eof())
                continue; // a blank line
            return Expected<Scaling>::fail(what + ": bad '<index> <min> <max>' line");
        }
        if (!(fields >> lo >> hi) || (fields >> extra)) {
            return Expected<Scaling>::fail(what + ": bad '<index> <min> <max>' line (truncated file?)");
        }
        if (idx < 1 || idx > 100000)
            return Expected<Scaling>::fail(what + ": feature index out of range");
        const auto k = static_cast<std::size_t>(idx);
        if (s.min.size() < k) {
            s.min.resize(k, 0.0); // indices svm-scale left out were constant: dropped
            s.max.resize(k, 0.0);
        }
        s.min[k - 1] = lo;
        s.max[k - 1] = hi;
    }
    return Expected<Scaling>::ok(std::move(s));
}

} // namespace brace::learn
