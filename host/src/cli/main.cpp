// brace: the host command line. Each subcommand is one file (cmd_<name>.cpp) that registers itself;
// this file only dispatches and turns exceptions into the one-line error format.
// Exit codes: 0 success, 1 runtime error, 2 usage error. Errors: "brace: error: <what> (<why>); <fix>".
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "brace/hello_t.hpp"
#include "command.hpp"

namespace brace::cli {

std::map<std::string, Command> &registry() {
    static std::map<std::string, Command> commands;
    return commands;
}

namespace {

void print_help(std::FILE *out) {
    std::fprintf(out, "usage: brace <command> [options]\n\ncommands:\n");
    for (const auto &[name, cmd] : registry()) {
        std::fprintf(out, "  %-12s %s\n", name.c_str(), cmd.summary.c_str());
    }
    std::fprintf(out, "\nbrace --help: this text; brace <command> --help: the command's options.\n");
}

int version(const std::vector<std::string> &argv) {
    if (argv.size() > 1 && (argv[1] == "--help" || argv[1] == "-h")) {
        std::printf("usage: brace version\n\nPrints the brace version and the link protocol version.\n");
        return 0;
    }
    if (argv.size() > 1)
        throw UsageError("brace version takes no arguments, not '" + argv[1] + "'");
    std::printf("brace 0.1.0, link protocol %d\n", static_cast<int>(brace::hello_t::PROTOCOL_VERSION));
    return 0;
}

BRACE_COMMAND("version", "print the brace and link protocol versions", version);

} // namespace
} // namespace brace::cli

int main(int argc, char **argv) {
    using namespace brace::cli;
    if (argc < 2) {
        print_help(stderr);
        return 2;
    }
    const std::string name = argv[1];
    if (name == "--help" || name == "-h" || name == "help") {
        print_help(stdout);
        return 0;
    }
    auto it = registry().find(name);
    if (it == registry().end()) {
        std::fprintf(stderr, "brace: error: unknown command '%s' (not one of the commands below); see brace --help\n",
                     name.c_str());
        print_help(stderr);
        return 2;
    }
    std::vector<std::string> args(argv + 1, argv + argc);
    try {
        return it->second.run(args);
    } catch (const UsageError &e) {
        std::fprintf(stderr, "brace: error: %s; see brace %s --help\n", e.what(), name.c_str());
        return 2;
    } catch (const std::exception &e) {
        std::fprintf(stderr, "brace: error: %s\n", e.what());
        return 1;
    }
}
