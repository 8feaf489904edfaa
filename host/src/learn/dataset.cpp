// libsvm text datasets: parsing (with line numbers in errors) and writing.
#include <cstdio>
#include <fstream>
#include <sstream>

#include "brace/learn.hpp"

namespace brace::learn {

int Dataset::dim() const {
    std::size_t d = 0;
    for (const auto &r : x)
        d = std::max(d, r.size());
    return static_cast<int>(d);
}

void Dataset::add(int label, std::vector<double> features) {
    y.push_back(label);
    x.push_back(std::move(features));
}

Expected<Dataset> parse_libsvm(const std::string &text, const std::string &what) {
    Dataset d;
    std::istringstream in(text);
    std::string line;
    int lineno = 0;
    while (std::getline(in, line)) {
        ++lineno;
        std::istringstream ls(line);
        std::string tok;
        if (!(ls >> tok))
            continue; // blank line
        const std::string where = what + ":" + std::to_string(lineno);
        char *end = nullptr;
        const double lab = std::strtod(tok.c_str(), &end);
        if (*end != '\0' || (lab != 1.0 && lab != -1.0)) {
            return Expected<Dataset>::fail(where + ": bad label '" + tok + "' (grasp labels are +1 or -1)");
        }
        std::vector<double> row;
        int last = 0;
        while (ls >> tok) {
            const auto colon = tok.find(':');
            if (colon == std::string::npos) {
                return Expected<Dataset>::fail(where + ": bad token '" + tok + "' (expected index:value)");
            }
            char *e1 = nullptr, *e2 = nullptr;
            const long idx = std::strtol(tok.c_str(), &e1, 10);
            const double v = std::strtod(tok.c_str() + colon + 1, &e2);
            if (e1 != tok.c_str() + colon || *e2 != '\0' || colon + 1 == tok.size()) {
                return Expected<Dataset>::fail(where + ": bad token '" + tok + "' (expected index:value)");
            }
            if (idx <= last || idx > 100000) {
                return Expected<Dataset>::fail(where + ": feature index " + std::to_string(idx) +
                                               " out of order (indices increase from 1)");
            }
            row.resize(static_cast<std::size_t>(idx), 0.0);
            row[static_cast<std::size_t>(idx - 1)] = v;
            last = static_cast<int>(idx);
        }
        d.add(lab > 0 ? 1 : -1, std::move(row));
    }
    const int dim = d.dim();
    for (auto &r : d.x)
        r.resize(static_cast<std::size_t>(dim), 0.0);
    return Expected<Dataset>::ok(std::move(d));
}

Expected<Dataset> read_libsvm(const std::string &path) {
    std::ifstream f(path);
    if (!f)
        return Expected<Dataset>::fail("cannot read dataset " + path + " (missing or unreadable)");
    std::stringstream ss;
    ss << f.rdbuf();
    auto d = parse_libsvm(ss.str(), path);
    if (d && d->size() == 0)
        return Expected<Dataset>::fail("dataset " + path + " is empty (no labelled lines)");
    return d;
}

std::string format_libsvm(const Dataset &d) {
    std::string out;
    char buf[64];
    for (std::size_t k = 0; k < d.size(); ++k) {
        out += d.y[k] > 0 ? "+1" : "-1";
        for (std::size_t i = 0; i < d.x[k].size(); ++i) {
            std::snprintf(buf, sizeof buf, " %zu:%.6f", i + 1, d.x[k][i]);
            out += buf;
        }
        out += '\n';
    }
    return out;
}

} // namespace brace::learn
