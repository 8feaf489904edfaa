// A small command-line option parser for brace subcommands: "--name value", "--name=value", short
// aliases ("-o"), repeatable options, boolean flags and positionals (a "-" followed by a digit is a
// number, not an option). Every misuse throws brace::cli::UsageError (exit 2).
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <stdexcept>
#include <vector>

#include "brace/expected.hpp"

namespace brace::cli {

// The value of an Expected, or its error thrown as a runtime error (exit 1 with its message).
template <class T>
T must(Expected<T> e) {
    if (!e)
        throw std::runtime_error(e.error);
    return std::move(*e.value);
}

class Options {
public:
    // args: the command's arguments after its name. valued: options taking a value; flags: options
    // without one; aliases: short name -> long name ("-o" -> "--output").
    Options(const std::vector<std::string> &args, const std::set<std::string> &valued,
            const std::set<std::string> &flags, const std::map<std::string, std::string> &aliases = {});

    bool help() const { return help_; }
    bool flag(const std::string &name) const { return flags_.count(name) != 0; }
    std::optional<std::string> get(const std::string &name) const; // last value given
    std::vector<std::string> all(const std::string &name) const;   // every value, in order
    std::string required(const std::string &name) const;           // UsageError when absent
    std::optional<double> number(const std::string &name) const;   // UsageError when not a number
    std::optional<long> integer(const std::string &name) const;    // UsageError when not an integer
    const std::vector<std::string> &positional() const { return positional_; }

    static double parse_number(const std::string &what, const std::string &text);
    // "A,B,..." -> exactly n numbers (UsageError naming `what` and the expected form otherwise).
    static std::vector<double> parse_list(const std::string &what, const std::string &text, std::size_t n,
                                          const std::string &form);
    // "U,V" -> two numbers.
    static std::pair<double, double> parse_pair(const std::string &what, const std::string &text);

private:
    bool help_ = false;
    std::set<std::string> flags_;
    std::multimap<std::string, std::string> values_;
    std::vector<std::string> order_;
    std::vector<std::string> positional_;
};

} // namespace brace::cli
