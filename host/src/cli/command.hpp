// The CLI's command registry: each subcommand lives in its own cmd_<name>.cpp and registers itself
// with a static BRACE_COMMAND(...) line, so adding a command never touches main.cpp.
#pragma once

#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace brace::cli {

// argv[0] is the command name; returns the process exit code (0 ok, 1 runtime error, 2 usage error).
using CommandFn = std::function<int(const std::vector<std::string> &args)>;

struct Command {
    std::string name;
    std::string summary; // one line for `brace --help`
    CommandFn run;
};

std::map<std::string, Command> &registry();

struct Registrar {
    Registrar(std::string name, std::string summary, CommandFn fn) {
        registry()[name] = Command{name, std::move(summary), std::move(fn)};
    }
};

// A usage error: main prints "brace: error: <what>" and exits 2.
struct UsageError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

} // namespace brace::cli

#define BRACE_CONCAT_(a, b) a##b
#define BRACE_CONCAT(a, b)  BRACE_CONCAT_(a, b)
#define BRACE_COMMAND(name, summary, fn)                                                                               \
    static ::brace::cli::Registrar BRACE_CONCAT(brace_command_, __LINE__)(name, summary, fn)
