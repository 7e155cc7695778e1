// Running the built `facestation` (or any shell command) from a test, as users run it: exit status,
// stdout and stderr, with the output kept in files of the test's folder. Shared by the suites that
// test commands end to end.
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace facestation::testing {

inline std::string slurp(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

struct CliRun {
    int status = -1;
    std::string out, err;
    // The last non-empty line of stderr: where the one-line error is (progress lines come before it).
    std::string last_err_line() const {
        std::istringstream in(err);
        std::string line, last;
        while (std::getline(in, line))
            if (!line.empty()) last = line;
        return last;
    }
};

// Runs `cmd` in a shell, its output going to files in `dir`.
inline CliRun run_shell(const std::filesystem::path& dir, const std::string& cmd) {
    const auto out = dir / "stdout.txt", err = dir / "stderr.txt";
    const int rc = std::system((cmd + " >'" + out.string() + "' 2>'" + err.string() + "'").c_str());
    return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, slurp(out), slurp(err)};
}

}  // namespace facestation::testing
